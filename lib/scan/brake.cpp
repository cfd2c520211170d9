#include "scan/brake.h"

#include <cmath>

namespace robus::scan {

bool brake_to_rest(const control::RobotModel& model, control::RobotData& data, arm::Arm& arm,
                   const BrakeOptions& o) {
  const int max_cycles = static_cast<int>(std::ceil(o.max_s / arm.cycle_s()));
  bool rest = false;
  const double T = o.time_constant_s;
  arm::Vector7d q_stop = arm::Vector7d::Zero();
  try {
    for (int k = 0; k < max_cycles; ++k) {
      const arm::JointState js = arm.joint_state();
      if (!js.q.allFinite() || !js.dq.allFinite()) break;
      if (k == 0) q_stop = js.q + T * js.dq;
      rest = js.dq.norm() < o.rest_speed_rad_per_s;
      if (rest && k >= o.min_cycles) break;
      control::update(model, data, js.q, js.dq);
      const arm::Vector7d decel = js.dq / T + (js.q - q_stop) / (4.0 * T * T);
      const arm::Vector7d tau = (-(data.A * decel)).cwiseMax(-o.torque_cap_Nm).cwiseMin(o.torque_cap_Nm);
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
