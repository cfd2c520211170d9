#pragma once
// The controller's robot model for a scan: a URDF file, or the compiled-in Panda
// (examples/robots/panda_arm.urdf) when no file is given, with the tool transform of the scan
// configuration. A URDF the model refuses (wrong joint count, missing inertials, malformed)
// is an InputError naming the file (exit 2). The text is kept (robot::UrdfText) so that a
// simulated plant can be built from the same description, on its own.
#include <string>

#include "control/robot_model.h"
#include "robot/serial_chain.h"
#include "scan/scan_config.h"

namespace robus::scan {

// Empty path: the built-in Panda. InputError when the file cannot be read.
robot::UrdfText read_robot_urdf(const std::string& urdf_path);

control::RobotModel load_robot_model(const robot::UrdfText& urdf, const ScanConfig& config);
// read_robot_urdf, then load_robot_model.
control::RobotModel load_robot_model(const std::string& urdf_path, const ScanConfig& config);

}  // namespace robus::scan
