#include "scan/brake.h"

#include <cmath>

namespace robus::scan {

bool brake_to_rest(const control::RobotModel& model, control::RobotData& data, arm::Arm& arm,
                   const BrakeOptions& o) {
  const int max_cycles = static_cast<int>(std::ceil(o.max_s / arm.cycle_s()));
  bool rest = false;
  try {
    for (int k = 0; k < max_cycles; ++k) {
      const arm::JointState js = arm.joint_state();
      if (!js.q.allFinite() || !js.dq.allFinite()) break;
      rest = js.dq.norm() < o.rest_speed_rad_per_s;
      if (rest && k >= o.min_cycles) break;
      control::update(model, data, js.q, js.dq);
      const arm::Vector7d tau = (-(data.A * js.dq) / o.time_constant_s).cwiseMax(-o.torque_cap_Nm).cwiseMin(o.torque_cap_Nm);
      arm.command(tau);
      arm.wait_cycle();
    }
    arm.command(arm::Vector7d::Zero());
  } catch (const std::exception&) {
    return false;
  }
  return rest;
}

}  // namespace robus::scan
