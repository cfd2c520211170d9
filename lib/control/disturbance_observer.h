#pragma once
// Joint torque compensation for an arm the model does not describe exactly: a model-based
// friction feed-forward, a momentum-based disturbance observer for what the models miss
// (friction error, a wrong payload, torque offsets), and the gravity of a configured tool.
//
// The observer (De Luca's generalised-momentum residual) on the model tau = A ddq + b + (g,
// compensated by the arm):  with p = A dq,
//   r_k = K_O ( p_k - p_0 - sum_j ( u_j - b_j + Adot_j dq_j + r_(j-1) ) dt )
// so that dr/dt = K_O (tau_dist - r): r is the disturbance torque through a first-order low pass
// of bandwidth K_O, without joint accelerations. u is the torque the motors applied beyond the
// modelled friction (the last command minus the feed-forward; Adot by a finite difference of A).
// The contact wrench is a disturbance too, but a wanted one: its joint torque J^T [-F_s; -M_s]
// (F_s, M_s the force and moment the probe applies on the tissue, about the task point, from the
// wrist F/T) is removed from r before r is compensated, so that the force and motion
// controllers still feel the tissue. The compensation is bounded per joint (a fraction of the effort).
#include <Eigen/Core>

#include "control/robot_model.h"
#include "robot/joint_friction.h"

namespace robus::control {

struct DisturbanceCompensationOptions {
  bool disturbance_observer = true;   // compensate the observer's (contact-free) residual
  double observer_gain_per_s = 25.0;  // K_O: the residual's bandwidth (1/s)
  double observer_limit_fraction = 0.15;  // |residual compensation| <= this x the joint's effort
  // In contact the residual is compensated too (true), or only the payload it showed in free
  // space (false: the residual's weight-like part, m_hat g at the tool's centre, estimated while
  // the arm is out of contact; the motion controller then yields to the tissue as the paper's).
  bool observer_in_contact = true;
  double payload_estimate_rate_per_s = 2.0;  // low pass of the free-space payload estimate (1/s)
  bool friction_compensation = true;  // add the friction model's torque tau_f(dq)
  robot::JointFrictionParameters friction;  // what the controller believes the arm's friction is
  double tool_mass_kg = 0.0;          // tool mass the arm's own gravity model does not know
  Eigen::Vector3d tool_com_m{0.0, 0.0, 0.05};  // its centre of mass in the flange frame
  Eigen::Vector3d gravity_m_per_s2{0.0, 0.0, -9.81};  // base frame
};

struct DisturbanceCompensationOutput {
  Vector7d torque = Vector7d::Zero();     // to add to the law's torque (N m)
  Vector7d residual = Vector7d::Zero();   // the observer's contact-free disturbance estimate
  Vector7d friction = Vector7d::Zero();   // the feed-forward tau_f(dq)
  Vector7d tool_gravity = Vector7d::Zero();
  double payload_estimate_kg = 0.0;       // the free-space residual's weight at tool_com_m
};

class DisturbanceCompensation {
 public:
  DisturbanceCompensation(const DisturbanceCompensationOptions& options, const Vector7d& effort_limits);
  // Start the observer at this state (its residual zero).
  void reset(const RobotData& data);
  // One cycle at the state of `data` (updated at q, dq): `applied` the torque command sent the
  // previous cycle (compensation included; without gravity when the arm compensates it),
  // `sensed_force` the force on the tissue (base frame, bias removed), `sensed_moment` its
  // moment about the task point (base frame). No allocation.
  const DisturbanceCompensationOutput& update(const RobotData& data, const Vector7d& applied,
                                             const Eigen::Vector3d& sensed_force,
                                             const Eigen::Vector3d& sensed_moment, bool in_contact, double dt);
  const DisturbanceCompensationOutput& output() const { return out_; }
  const DisturbanceCompensationOptions& options() const { return o_; }

 private:
  Vector7d weight_torque(const RobotData& data, double mass_kg) const;

  DisturbanceCompensationOptions o_;
  Vector7d limit_;
  bool started_ = false;
  Matrix7d previous_A_ = Matrix7d::Zero();
  Vector7d p0_ = Vector7d::Zero(), integral_ = Vector7d::Zero(), r_ = Vector7d::Zero();
  Vector7d previous_friction_ = Vector7d::Zero();
  DisturbanceCompensationOutput out_;
};

// The point Jacobian (linear rows) of a point fixed to the flange at `point_in_flange`, from the
// task-point Jacobian of `data`: J_v(c) = J_v - [c - p]_x J_w.
Eigen::Matrix<double, 3, 7> flange_point_jacobian(const RobotData& data, const Eigen::Vector3d& point_in_flange);

}  // namespace robus::control
