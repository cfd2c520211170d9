#pragma once
// The controller's robot model for a scan: a URDF file, or the compiled-in Panda
// (examples/robots/panda_arm.urdf) when no file is given, with the tool transform of the scan
// configuration. A URDF the model refuses (wrong joint count, missing inertials, malformed)
// is an InputError naming the file (exit 2).
#include <string>

#include "control/robot_model.h"
#include "scan/scan_config.h"

namespace robus::scan {

// The default robot's URDF text.
const char* default_robot_urdf();

control::RobotModel load_robot_model(const std::string& urdf_path, const ScanConfig& config);

}  // namespace robus::scan
