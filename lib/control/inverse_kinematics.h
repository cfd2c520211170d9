#pragma once
// Inverse kinematics of the task point (probe face centre), used before the arm moves: to
// check that every pose of a planned or replayed path is reachable inside the joint limits
// (with margins), and to give the null-space posture task a joint configuration that suits the
// path. Damped least squares on the 6-D pose error with the joints clamped into their
// margin-shrunk limits every iteration and a small pull toward a preferred posture in the
// null space. Not used inside the 1 kHz cycle.
#include <Eigen/Geometry>

#include "control/robot_model.h"

namespace robus::control {

struct InverseKinematicsOptions {
  int max_iterations = 300;
  double damping = 0.02;                   // lambda of (J J^T + lambda^2 I)^-1
  double max_step_rad = 0.2;               // per-iteration joint step bound
  double joint_margin_rad = 0.05;          // keep this far inside [lower, upper]
  double posture_gain = 0.05;              // null-space pull toward `posture` per iteration
  double position_tolerance_m = 2e-4;      // converged when both errors are below these
  double orientation_tolerance_rad = 2e-3;
};

struct InverseKinematicsResult {
  bool converged = false;
  Vector7d q = Vector7d::Zero();
  double position_error_m = 0.0;
  double orientation_error_rad = 0.0;
  int iterations = 0;
};

// Solve for the joint angles that put the task frame at `target` (base frame), starting at
// `seed`. `data` is scratch. The result always lies inside the margin-shrunk joint limits.
InverseKinematicsResult solve_inverse_kinematics(const RobotModel& model, RobotData& data,
                                                 const Eigen::Isometry3d& target, const Vector7d& seed,
                                                 const Vector7d& posture,
                                                 const InverseKinematicsOptions& options = {});

// Clamp q into the joint limits shrunk by `margin`.
Vector7d clamp_to_limits(const RobotModel& model, const Vector7d& q, double margin);

}  // namespace robus::control
