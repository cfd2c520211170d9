#pragma once
// The simulated arm in a test: the plant compiled from the built-in Panda's URDF on its own,
// carrying the same probe (tool transform, flange link) as the controller's model under test.
#include <cmath>
#include <string>

#include "control/robot_model.h"
#include "robot/serial_chain.h"
#include "sim/simulated_arm.h"

namespace robus::test {

inline std::string panda_urdf() { return robot::default_robot_urdf(); }

inline sim::SimulatedArmOptions with_probe_of(sim::SimulatedArmOptions options, const control::RobotModel& model) {
  options.tool = model.tool_transform();
  options.tip_link = model.tip_link();
  return options;
}

// Flange -> probe face centre: 0.18 m out along the flange axis, the probe's n (toward its
// tail) pointing back at the flange.
inline Eigen::Isometry3d probe_tool() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 0.18);
  T.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return T;
}

// The example Panda URDF with that probe (one model per test binary).
inline const control::RobotModel& panda_with_probe() {
  static const control::RobotModel m =
      control::RobotModel::from_urdf_file(ROBUS_EXAMPLES_DIR "/robots/panda_arm.urdf", probe_tool());
  return m;
}

}  // namespace robus::test
