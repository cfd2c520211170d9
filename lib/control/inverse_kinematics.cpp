#include "control/inverse_kinematics.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "control/unified_controller.h"

namespace robus::control {

Vector7d clamp_to_limits(const RobotModel& model, const Vector7d& q, double margin) {
  Vector7d out = q;
  const auto& limits = model.joint_limits();
  for (int i = 0; i < kDof; ++i) {
    if (limits[i].continuous) continue;
    const double lo = limits[i].lower + margin, hi = limits[i].upper - margin;
    out[i] = lo <= hi ? std::clamp(q[i], lo, hi) : 0.5 * (limits[i].lower + limits[i].upper);
  }
  return out;
}

InverseKinematicsResult solve_inverse_kinematics(const RobotModel& model, RobotData& data,
                                                 const Eigen::Isometry3d& target, const Vector7d& seed,
                                                 const Vector7d& posture, const InverseKinematicsOptions& o) {
  InverseKinematicsResult r;
  r.q = clamp_to_limits(model, seed, o.joint_margin_rad);
  for (r.iterations = 0; r.iterations <= o.max_iterations; ++r.iterations) {
    update_kinematics(model, data, r.q);
    Vector6d e;
    e.head<3>() = target.translation() - data.position;
    e.tail<3>() = -rotation_error(data.rotation, target.linear());
    r.position_error_m = e.head<3>().norm();
    r.orientation_error_rad = e.tail<3>().norm();
    if (r.position_error_m < o.position_tolerance_m && r.orientation_error_rad < o.orientation_tolerance_rad) {
      r.converged = true;
      break;
    }
    if (r.iterations == o.max_iterations) break;
    // Damping fades with the error so the last millimetres converge quadratically.
    const double scale = std::min(1.0, (r.position_error_m + 0.1 * r.orientation_error_rad) / 0.05);
    const double lambda = o.damping * scale;
    // Joints at a limit whose step would push further out are locked (their Jacobian column
    // removed) and the step recomputed, so the others take over instead of the solve stalling.
    Matrix6x7d J = data.J;
    Vector7d step = Vector7d::Zero();
    bool locked[kDof] = {};
    for (int pass = 0; pass < kDof; ++pass) {
      const Matrix6d JJt = J * J.transpose() + lambda * lambda * Matrix6d::Identity();
      const Eigen::LDLT<Matrix6d> ldlt(JJt);
      const Matrix7x6d Jpinv = J.transpose() * ldlt.solve(Matrix6d::Identity());
      Matrix7d N = Matrix7d::Identity() - Jpinv * J;
      for (int i = 0; i < kDof; ++i)
        if (locked[i]) N.row(i).setZero();
      step = Jpinv * e + scale * N * (o.posture_gain * (posture - r.q));
      bool changed = false;
      const auto& limits = model.joint_limits();
      for (int i = 0; i < kDof; ++i) {
        if (locked[i] || limits[i].continuous) continue;
        const bool at_low = r.q[i] <= limits[i].lower + o.joint_margin_rad + 1e-9 && step[i] < 0.0;
        const bool at_high = r.q[i] >= limits[i].upper - o.joint_margin_rad - 1e-9 && step[i] > 0.0;
        if (at_low || at_high) {
          locked[i] = true;
          J.col(i).setZero();
          changed = true;
        }
      }
      if (!changed) break;
    }
    for (int i = 0; i < kDof; ++i)
      if (locked[i]) step[i] = 0.0;
    const double biggest = step.cwiseAbs().maxCoeff();
    if (biggest > o.max_step_rad) step *= o.max_step_rad / biggest;
    r.q = clamp_to_limits(model, r.q + step, o.joint_margin_rad);
  }
  return r;
}

}  // namespace robus::control
