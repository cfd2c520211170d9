#include "scan/command_shaping.h"

#include <algorithm>
#include <cmath>

namespace robus::scan {

ShapedTarget project_into_workspace(const Eigen::Vector3d& target_ph, const SafetyLimits& lim, double t) {
  ShapedTarget r;
  r.position_ph = target_ph;
  const Eigen::Vector3d clamped = target_ph.cwiseMax(lim.workspace_min_m).cwiseMin(lim.workspace_max_m);
  if ((clamped - target_ph).norm() > 1e-9) {
    r.events.add({t, SafetyEventKind::kWorkspaceProjection, -1, (clamped - target_ph).norm(), 0.0, false, 1});
    r.position_ph = clamped;
  }
  return r;
}

ShapedForce shape_force_command(double target_N, control::JerkLimitedFilter<1>& filter, const SafetyLimits& lim,
                                double t) {
  ShapedForce r;
  if (target_N > lim.force_cap_N) {
    r.events.add({t, SafetyEventKind::kForceCommandSaturated, -1, target_N, lim.force_cap_N, false, 1});
    target_N = lim.force_cap_N;
  }
  filter.update(target_N);
  r.goal_N = std::min(filter.position()[0], lim.force_cap_N);
  return r;
}

void soft_velocity_limit(control::Vector7d& tau, const control::Vector7d& dq, const JointCaps& caps,
                         const SafetyLimits& lim) {
  // (The law's null space can otherwise spin a light joint pair, shoulder and upper arm, at
  // little cost to the task, up to the hard stop.)
  for (int i = 0; i < 7; ++i) {
    const double soft = lim.soft_velocity_fraction * caps.velocity[i] / lim.joint_velocity_fraction;
    const double excess = std::abs(dq[i]) - soft;
    if (excess > 0.0) tau[i] -= std::copysign(lim.soft_velocity_damping_Nms * excess, dq[i]);
  }
}

ShapedTorque saturate_torque(const control::Vector7d& tau, const JointCaps& caps, double t) {
  ShapedTorque r;
  r.torque = tau;
  for (int i = 0; i < 7; ++i)
    if (std::abs(r.torque[i]) > caps.torque[i]) {
      r.events.add({t, SafetyEventKind::kTorqueSaturated, i, r.torque[i], caps.torque[i], false, 1});
      r.torque[i] = std::clamp(r.torque[i], -caps.torque[i], caps.torque[i]);
    }
  return r;
}

ShapedTorque shape_torque(const control::Vector7d& tau_law, const control::Vector7d& dq, const JointCaps& caps,
                          const SafetyLimits& lim, double t) {
  control::Vector7d tau = tau_law;
  soft_velocity_limit(tau, dq, caps, lim);
  return saturate_torque(tau, caps, t);
}

}  // namespace robus::scan
