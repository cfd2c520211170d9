# The layers of lib/ and which layers each may include: the one place this is written down
# (docs/architecture.md shows it as a picture). cmake/check_layers.cmake enforces it on every
# `#include "LAYER/..."` in lib/, at configure time and as the ctest test layers.check.
# A layer's build target links only layers listed here.
set(ROBUS_LAYERS core io image force mesh vision robot plan control arm sai ribs volume record scan sim bench report)

set(ROBUS_LAYER_ALLOWED_core    "")
set(ROBUS_LAYER_ALLOWED_io      core)
set(ROBUS_LAYER_ALLOWED_image   core io)
set(ROBUS_LAYER_ALLOWED_force   core io)
set(ROBUS_LAYER_ALLOWED_mesh    core io)
# Stereo calibration and matching (OpenCV), camera-to-robot registration (the robot poses of a
# session through volume's pose interpolation).
set(ROBUS_LAYER_ALLOWED_vision  core io mesh volume)
set(ROBUS_LAYER_ALLOWED_robot   core)
set(ROBUS_LAYER_ALLOWED_plan    core io mesh)
set(ROBUS_LAYER_ALLOWED_control core force robot)
set(ROBUS_LAYER_ALLOWED_arm     core)
# The SAI/OpenSai Redis protocol: the controller's arm over Redis and the driver's side of it.
set(ROBUS_LAYER_ALLOWED_sai     core arm)
set(ROBUS_LAYER_ALLOWED_ribs    core io mesh plan)
set(ROBUS_LAYER_ALLOWED_volume  core io image)
set(ROBUS_LAYER_ALLOWED_record  core io image arm)
set(ROBUS_LAYER_ALLOWED_scan    core io image force mesh robot plan control arm ribs volume)
set(ROBUS_LAYER_ALLOWED_sim     core io image mesh robot arm)
# The simulated bench composes the simulator with the scan and record layers for the tools, and
# opens the arm a tool names (the bench or a SAI driver over Redis).
set(ROBUS_LAYER_ALLOWED_bench   core io image force mesh robot plan control arm sai ribs volume record scan sim)
# The scan report reads a session directory's files (JSON, HDF5, PLY, PNG) through io only.
set(ROBUS_LAYER_ALLOWED_report  core io)
