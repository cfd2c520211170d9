#pragma once
// The simulated arm in a test: the plant compiled from the built-in Panda's URDF on its own,
// carrying the same probe (tool transform, flange link) as the controller's model under test.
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

}  // namespace robus::test
