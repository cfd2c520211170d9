#include "scan/brake.h"

#include <algorithm>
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
      arm::Vector7d tau = (-(data.A * decel)).cwiseMax(-o.torque_cap_Nm).cwiseMin(o.torque_cap_Nm);
      if (!arm.gravity_compensated()) tau += data.g;  // the cap is on the braking part only
      arm.command(tau);
      arm.wait_cycle();
    }
    // Released: zero torque for an arm that holds itself up, g(q) for one that does not.
    arm::Vector7d hold = arm::Vector7d::Zero();
    if (!arm.gravity_compensated()) {
      const arm::JointState js = arm.joint_state();
      if (js.q.allFinite()) {
        control::update(model, data, js.q, arm::Vector7d::Zero());
        hold = data.g;
      }
    }
    arm.command(hold);
  } catch (const std::exception&) {
    return false;
  }
  return rest;
}

double retract_after_stop(const control::RobotModel& model, control::RobotData& data, arm::Arm& arm,
                          const RetractOptions& o) {
  try {
    const arm::JointState start = arm.joint_state();
    if (!start.q.allFinite()) return 0.0;
    control::update(model, data, start.q, arm::Vector7d::Zero());
    const Eigen::Vector3d p0 = data.position;
    Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
    target.linear() = data.rotation;
    target.translation() = p0 + o.distance_m * data.rotation.col(2);
    control::InverseKinematicsOptions io;
    io.joint_margin_rad = o.joint_margin_rad;
    const control::InverseKinematicsResult ik =
        control::solve_inverse_kinematics(model, data, target, start.q, start.q, io);
    if (!ik.converged) return 0.0;
    const arm::Vector7d dq_total = ik.q - start.q;
    const double duration =
        std::max(o.min_duration_s, 1.5 * dq_total.cwiseAbs().maxCoeff() / o.joint_speed_rad_per_s);
    const int cycles = static_cast<int>(std::ceil(duration / arm.cycle_s()));
    const double T = o.time_constant_s;
    constexpr double kPi = 3.14159265358979323846;
    for (int k = 0; k <= cycles + static_cast<int>(0.5 / arm.cycle_s()); ++k) {
      const arm::JointState js = arm.joint_state();
      if (!js.q.allFinite() || !js.dq.allFinite()) break;
      // A cosine blend from start to target: zero velocity at both ends.
      const double u = std::min(1.0, static_cast<double>(k) / cycles);
      const double s = 0.5 - 0.5 * std::cos(kPi * u);
      const double ds = k < cycles ? 0.5 * kPi * std::sin(kPi * u) / duration : 0.0;
      const arm::Vector7d q_ref = start.q + s * dq_total, dq_ref = ds * dq_total;
      control::update(model, data, js.q, js.dq);
      const arm::Vector7d acc = (q_ref - js.q) / (4.0 * T * T) + (dq_ref - js.dq) / T;
      arm::Vector7d tau = data.A * acc;
      if (!arm.gravity_compensated()) tau += data.g;
      arm.command(tau.cwiseMax(-o.torque_cap_Nm).cwiseMin(o.torque_cap_Nm));
      arm.wait_cycle();
    }
    arm.command(arm::Vector7d::Zero());
    const arm::JointState end = arm.joint_state();
    if (!end.q.allFinite()) return 0.0;
    control::update(model, data, end.q, end.dq);
    return std::max(0.0, (data.position - p0).dot(target.linear().col(2)));
  } catch (const std::exception&) {
    return 0.0;
  }
}

}  // namespace robus::scan
