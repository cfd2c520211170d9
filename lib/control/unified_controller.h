#pragma once
// Khatib's unified motion and force controller in operational space, exactly as the paper
// writes it ("Operational Space Robot Controller"):
//
//   F_m = Lambda_hat Omega_m ( -K_pm e_m - K_vm xdot )
//   F_f = Omega_f ( F_d - K_pf (F_s - F_d) - K_if int(F_s - F_d) - K_vf xdot )
//   F   = F_f + F_m + mu_hat + p_hat
//   Gamma = J^T F + N^T Gamma_0,   Gamma_0 = -K_pq (q - q_0) - K_vq dq   (posture holding)
//
// and one term beyond the paper (ControllerGains::contact_drag_feedforward, 0 = the paper's
// law): in contact F also carries the sensed tangential contact force,
//
//   F_t = k_t LP_w clamp( (I - n n^T) F_s, |.| <= r_t max(0, n . F_s) ),
//
// so that the motion task does not yield to the tissue's drag (gel friction, ploughing, the
// skin's tangential stretch): without it the probe trails its goal by |F_t| / (Lambda K_pm),
// which an arm's joint stiction happened to hold and a friction-compensated arm no longer does
// (docs/robot-model.md). The bound r_t (a friction cone on the measured normal force) keeps a
// probe blocked by an obstacle from feeding its own push back into the command; the first-order
// low pass LP_w (bandwidth w) keeps the term out of the fast dynamics (stick-slip of a joint
// with much Coulomb friction against it made a 7 Hz force ripple on the tissue).
//
// with the task specification matrices from the contact direction n (rotation always in
// motion space):  Omega_f = [n n^T 0; 0 0],  Omega_m = [I - n n^T 0; 0 I],  and pure motion
// control (Omega_f = 0) in free space. e_m = [x_t - x_dt; delta phi], delta phi the rotation
// error vector of R relative to R_d. The paper's force modulation blends the desired force
// toward F_d,min when the robot lags its motion goal:
//
//   F_d := alpha F_d,min + (1 - alpha) F_d,   alpha = 1 - exp(-beta ||Omega_m,t e_m,t||).
//
// Forces follow the paper's sign: F_s is the sensed force the end effector applies on the
// environment (its task force), F_d the desired one. Everything is fixed-size Eigen: compute()
// allocates nothing, for the 1 kHz cycle.
#include <Eigen/Core>
#include <Eigen/Geometry>

#include "control/robot_model.h"

namespace robus::control {

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector7d = Eigen::Matrix<double, 7, 1>;
using Matrix7d = Eigen::Matrix<double, 7, 7>;
using Jacobian = Eigen::Matrix<double, 6, 7>;

// Task specification matrices.
struct TaskSpecification {
  Matrix6d omega_f = Matrix6d::Zero();
  Matrix6d omega_m = Matrix6d::Identity();
  // Unit direction along which the end effector pushes on the environment (F_d = f n).
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  bool in_contact = false;
};
// Contact along unit n (the direction of the force applied on the environment, as the POD
// estimator signs it): force control along n, motion in the rest; rotation in motion space.
TaskSpecification contact_specification(const Eigen::Vector3d& n);
// Free space: pure motion control.
TaskSpecification free_space_specification();

struct ControllerGains {
  double kp_motion_translation = 400.0;   // 1/s^2 (unit-mass decoupled system)
  double kv_motion_translation = 40.0;    // 1/s
  double kp_motion_rotation = 400.0;
  double kv_motion_rotation = 40.0;
  double kp_force = 0.6;                  // dimensionless
  double ki_force = 8.0;                  // 1/s
  double kv_force = 20.0;                 // N s/m: velocity damping in force space
  double kp_posture = 50.0;               // N m / rad
  double kv_posture = 8.0;                // N m s / rad
  double integral_limit_N_s = 5.0;        // anti-windup bound of int(F_s - F_d)
  // Share k_t of the sensed tangential contact force the motion task cancels (0: the paper's
  // law, 1: all of it), bounded to contact_drag_limit_ratio (r_t) x the sensed normal force.
  double contact_drag_feedforward = 0.0;
  double contact_drag_limit_ratio = 0.4;
  double contact_drag_bandwidth_per_s = 5.0;  // w: low pass of the term (1/s)
};

struct ForceModulation {
  double beta = 200.0;          // 1/m, decay rate; 0 disables modulation
  double min_force_N = 3.0;     // F_d,min > 0 keeps contact
  // Blend the nominal desired force magnitude toward min_force_N by the motion-space
  // translation error (m).
  double modulate(double nominal_N, double motion_error_m) const;
};

// Everything the law needs from the robot model and sensors at this cycle.
struct TaskState {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();        // x_t (m)
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();    // R
  Vector6d velocity = Vector6d::Zero();                      // [v; omega]
  Eigen::Vector3d sensed_force = Eigen::Vector3d::Zero();    // F_s, force on the environment (N)
  Matrix6d lambda = Matrix6d::Identity();                    // Lambda_hat
  Vector6d mu = Vector6d::Zero();                            // mu_hat
  Vector6d p = Vector6d::Zero();                             // p_hat
  Jacobian jacobian = Jacobian::Zero();                      // J (at the contact point)
  Matrix7d nullspace = Matrix7d::Identity();                 // N = I - Jbar J
  Vector7d q = Vector7d::Zero(), dq = Vector7d::Zero();
};

// The law's inputs from a robot-model update at (q, dq) and the sensed task force (base frame).
// p is left zero when the arm compensates gravity itself (a Franka, the simulated arm).
TaskState task_state(const RobotData& data, const Vector7d& q, const Vector7d& dq,
                     const Eigen::Vector3d& sensed_force, bool arm_compensates_gravity = true);

struct TaskGoal {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();       // x_d,t
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();   // R_d
  double force_N = 0.0;                                     // desired force magnitude along n (F_d = f n)
  Vector7d posture = Vector7d::Zero();                      // q_0 of the null-space task
};

struct ControlOutput {
  Vector7d torque = Vector7d::Zero();     // Gamma
  Vector6d task_force = Vector6d::Zero(); // F
  Vector6d motion_error = Vector6d::Zero();  // e_m
  Eigen::Vector3d desired_force = Eigen::Vector3d::Zero();  // F_d after modulation
  Eigen::Vector3d contact_drag = Eigen::Vector3d::Zero();   // F_t, the fed-forward tangential force (N, base)
  double alpha = 0.0;                     // modulation blend
};

// F_t of the header: the share `share` of the tangential part of the sensed force F_s (off the
// unit normal n), its magnitude at most `limit_ratio` x the normal part n . F_s (zero when the
// probe pulls on the surface). Base frame, N.
Eigen::Vector3d contact_drag_feedforward(const Eigen::Vector3d& sensed_force, const Eigen::Vector3d& n, double share,
                                         double limit_ratio);

// Rotation error vector delta phi of R relative to R_d (axis-angle of R R_d^T, rad).
Eigen::Vector3d rotation_error(const Eigen::Matrix3d& R, const Eigen::Matrix3d& R_d);

class UnifiedController {
 public:
  explicit UnifiedController(const ControllerGains& gains = {}, const ForceModulation& modulation = {});
  // One control cycle of duration dt (s). `spec` comes from the contact direction estimate.
  const ControlOutput& compute(const TaskState& state, const TaskGoal& goal, const TaskSpecification& spec,
                               double dt);
  void reset_integrator() { force_integral_.setZero(); }
  const ControllerGains& gains() const { return gains_; }
  ForceModulation& modulation() { return modulation_; }

 private:
  ControllerGains gains_;
  ForceModulation modulation_;
  Eigen::Vector3d force_integral_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d contact_drag_ = Eigen::Vector3d::Zero();  // the low-passed F_t
  ControlOutput out_;
};

}  // namespace robus::control
