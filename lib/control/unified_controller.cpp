#include "control/unified_controller.h"

#include <algorithm>
#include <cmath>

namespace robus::control {

TaskSpecification contact_specification(const Eigen::Vector3d& n_in) {
  const Eigen::Vector3d n = n_in.normalized();
  TaskSpecification s;
  s.omega_f.setZero();
  s.omega_f.topLeftCorner<3, 3>() = n * n.transpose();
  s.omega_m.setIdentity();
  s.omega_m.topLeftCorner<3, 3>() = Eigen::Matrix3d::Identity() - n * n.transpose();
  s.normal = n;
  s.in_contact = true;
  return s;
}

TaskSpecification free_space_specification() { return TaskSpecification{}; }

double ForceModulation::modulate(double nominal_N, double motion_error_m) const {
  const double alpha = 1.0 - std::exp(-beta * std::max(0.0, motion_error_m));
  return alpha * min_force_N + (1.0 - alpha) * nominal_N;
}

Eigen::Vector3d contact_drag_feedforward(const Eigen::Vector3d& f_s, const Eigen::Vector3d& n, double share,
                                         double limit_ratio) {
  const double normal = n.dot(f_s);
  const Eigen::Vector3d tangential = f_s - normal * n;
  const double limit = limit_ratio * std::max(0.0, normal);
  const double size = tangential.norm();
  const double scale = size > limit ? limit / size : 1.0;  // limit >= 0, so size > 0 here
  return share * scale * tangential;
}

Eigen::Vector3d rotation_error(const Eigen::Matrix3d& R, const Eigen::Matrix3d& R_d) {
  const Eigen::AngleAxisd aa(R * R_d.transpose());
  return aa.angle() * aa.axis();
}

TaskState task_state(const RobotData& d, const Vector7d& q, const Vector7d& dq, const Eigen::Vector3d& sensed_force,
                     bool arm_compensates_gravity) {
  TaskState s;
  s.position = d.position;
  s.rotation = d.rotation;
  s.velocity = d.J * dq;
  s.sensed_force = sensed_force;
  s.lambda = d.Lambda;
  s.mu = d.mu;
  if (!arm_compensates_gravity) s.p = d.p;
  s.jacobian = d.J;
  s.nullspace = d.N;
  s.q = q;
  s.dq = dq;
  return s;
}

UnifiedController::UnifiedController(const ControllerGains& gains, const ForceModulation& modulation)
    : gains_(gains), modulation_(modulation) {}

const ControlOutput& UnifiedController::compute(const TaskState& s, const TaskGoal& g, const TaskSpecification& spec,
                                                double dt) {
  ControlOutput& o = out_;
  // Motion error e_m = [x_t - x_dt; delta phi].
  o.motion_error.head<3>() = s.position - g.position;
  o.motion_error.tail<3>() = rotation_error(s.rotation, g.rotation);

  Vector6d kp_e, kv_xdot;
  kp_e.head<3>() = gains_.kp_motion_translation * o.motion_error.head<3>();
  kp_e.tail<3>() = gains_.kp_motion_rotation * o.motion_error.tail<3>();
  kv_xdot.head<3>() = gains_.kv_motion_translation * s.velocity.head<3>();
  kv_xdot.tail<3>() = gains_.kv_motion_rotation * s.velocity.tail<3>();
  const Vector6d f_motion = s.lambda * (spec.omega_m * (-kp_e - kv_xdot));

  Vector6d f_force = Vector6d::Zero();
  o.alpha = 0.0;
  o.desired_force.setZero();
  if (spec.in_contact) {
    // Force modulation from the motion-space translation error.
    const Eigen::Matrix3d omega_mt = spec.omega_m.topLeftCorner<3, 3>();
    const double err = (omega_mt * o.motion_error.head<3>()).norm();
    o.alpha = 1.0 - std::exp(-modulation_.beta * err);
    const double f_mag = modulation_.modulate(g.force_N, err);
    const Eigen::Matrix3d omega_ft = spec.omega_f.topLeftCorner<3, 3>();
    o.desired_force = f_mag * spec.normal;
    const Eigen::Vector3d f_err = s.sensed_force - o.desired_force;
    force_integral_ += omega_ft * f_err * dt;
    const double lim = gains_.integral_limit_N_s;
    force_integral_ = force_integral_.cwiseMax(-lim).cwiseMin(lim);
    const Eigen::Vector3d ft = o.desired_force - gains_.kp_force * f_err - gains_.ki_force * force_integral_ -
                               gains_.kv_force * s.velocity.head<3>();
    f_force.head<3>() = omega_ft * ft;
    const Eigen::Vector3d drag = contact_drag_feedforward(s.sensed_force, spec.normal, gains_.contact_drag_feedforward,
                                                         gains_.contact_drag_limit_ratio);
    contact_drag_ += std::min(1.0, gains_.contact_drag_bandwidth_per_s * dt) * (drag - contact_drag_);
    o.contact_drag = contact_drag_;
    f_force.head<3>() += o.contact_drag;
  } else {
    force_integral_.setZero();
    contact_drag_.setZero();
    o.contact_drag.setZero();
  }
  o.task_force = f_force + f_motion + s.mu + s.p;
  const Vector7d tau0 = -gains_.kp_posture * (s.q - g.posture) - gains_.kv_posture * s.dq;
  o.torque = s.jacobian.transpose() * o.task_force + s.nullspace.transpose() * tau0;
  return o;
}

}  // namespace robus::control
