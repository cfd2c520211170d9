#include "control/disturbance_observer.h"

#include <algorithm>

namespace robus::control {

namespace {

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

}  // namespace

Eigen::Matrix<double, 3, 7> flange_point_jacobian(const RobotData& d, const Eigen::Vector3d& point_in_flange) {
  const Eigen::Vector3d c = d.flange * point_in_flange;
  return d.J.topRows<3>() - skew(c - d.position) * d.J.bottomRows<3>();
}

DisturbanceCompensation::DisturbanceCompensation(const DisturbanceCompensationOptions& options,
                                                 const Vector7d& effort_limits)
    : o_(options), limit_(options.observer_limit_fraction * effort_limits) {}

void DisturbanceCompensation::reset(const RobotData& d) {
  previous_A_ = d.A;
  p0_ = d.A * d.dq;
  integral_.setZero();
  r_.setZero();
  previous_friction_.setZero();
  started_ = true;
}

Vector7d DisturbanceCompensation::weight_torque(const RobotData& d, double mass_kg) const {
  // The joint torque of a weight m g at the tool's centre: J_v(c)^T (m g).
  return flange_point_jacobian(d, o_.tool_com_m).transpose() * (mass_kg * o_.gravity_m_per_s2);
}

const DisturbanceCompensationOutput& DisturbanceCompensation::update(const RobotData& d, const Vector7d& applied,
                                                                    const Eigen::Vector3d& sensed_force,
                                                                    const Eigen::Vector3d& sensed_moment, bool in_contact,
                                                                    double dt) {
  if (!started_) reset(d);
  out_.friction = o_.friction_compensation ? robot::joint_friction_torque(o_.friction, d.dq) : Vector7d::Zero();
  out_.tool_gravity = -weight_torque(d, o_.tool_mass_kg);  // the motors hold the configured tool
  // The momentum residual, fed with what the motors applied beyond the modelled friction and
  // the configured tool (both part of the model, so not disturbances).
  const Vector7d u = applied - previous_friction_ - out_.tool_gravity;
  const Matrix7d A_dot = (d.A - previous_A_) / dt;
  integral_ += (u - d.b + A_dot * d.dq + r_) * dt;
  r_ = o_.observer_gain_per_s * (d.A * d.dq - p0_ - integral_);
  previous_A_ = d.A;
  previous_friction_ = out_.friction;
  // The wanted part: the tissue pushing on the probe (-F_s, -M_s at the task point).
  const Vector7d contact = -(d.J.topRows<3>().transpose() * sensed_force + d.J.bottomRows<3>().transpose() * sensed_moment);
  out_.residual = r_ - contact;
  if (!in_contact) {
    // The payload the residual shows: least squares of r = J_v(c)^T (m g) for m, low-passed.
    const Vector7d unit = weight_torque(d, 1.0);
    const double m = unit.squaredNorm() > 1e-9 ? unit.dot(out_.residual) / unit.squaredNorm() : 0.0;
    out_.payload_estimate_kg += std::min(1.0, o_.payload_estimate_rate_per_s * dt) * (m - out_.payload_estimate_kg);
  }
  out_.torque = out_.friction + out_.tool_gravity;
  if (!o_.disturbance_observer) return out_;
  const Vector7d compensated =
      (in_contact && !o_.observer_in_contact) ? weight_torque(d, out_.payload_estimate_kg) : out_.residual;
  out_.torque -= compensated.cwiseMax(-limit_).cwiseMin(limit_);
  return out_;
}

}  // namespace robus::control
