#pragma once
// Bringing the arm to rest after a stop or before a new motion: joint torques that decelerate
// every joint with the same time constant and then hold it where a pure damper would have
// stopped it, tau = -A(q) (dq / T + (q - q_stop) / (4 T^2)), q_stop = q_0 + T dq_0 (critically
// damped). Scaling by the mass matrix keeps the damping stable on the light wrist joints, where
// a plain joint damping gain large enough for the shoulder would, at a 1 kHz cycle, overshoot
// every cycle and make the wrist chatter. The hold matters under a load the arm's own gravity
// compensation does not know (a payload error): a pure damper settles at a drift speed of
// T A^-1 tau_load, which on an arm whose wrist is light and far from the shoulder (the iiwa of
// examples/robots/iiwa14.urdf) stays above the rest speed; the hold turns it into a small offset.
#include "arm/arm_interface.h"
#include "control/inverse_kinematics.h"
#include "control/robot_model.h"

namespace robus::scan {

struct BrakeOptions {
  double time_constant_s = 0.05;  // T
  double torque_cap_Nm = 10.0;    // per joint
  double rest_speed_rad_per_s = 0.02;  // |dq| below this is at rest
  double max_s = 3.0;             // give up after this long
  int min_cycles = 0;             // brake at least this many cycles
};

// Returns true when the arm is at rest (and leaves it commanded with zero torque). Never
// throws for a non-finite joint state: it stops commanding and returns false.
bool brake_to_rest(const control::RobotModel& model, control::RobotData& data, arm::Arm& arm,
                   const BrakeOptions& options = {});

struct RetractOptions {
  double distance_m = 0.05;          // along the probe's own axis, away from the skin (+z of the task frame)
  double joint_speed_rad_per_s = 0.3;  // the largest joint's speed on the way
  double min_duration_s = 1.0;
  double time_constant_s = 0.05;     // of the tracking (critically damped, as the brake)
  double torque_cap_Nm = 10.0;       // per joint
  double joint_margin_rad = 0.05;    // the lifted posture stays this far inside the limits
};

// After a stop, at rest: lift the probe off the skin by `distance_m` along its axis, in joint
// space (the lifted pose solved by inverse kinematics, reached along a smooth straight joint
// path and tracked with the brake's mass-scaled law). The F/T is not used: it may be what
// failed. Returns the distance lifted (m; 0 when the pose has no solution inside the margins,
// the joint state turns non-finite, or the arm fails), and leaves the arm commanded with zero
// torque.
double retract_after_stop(const control::RobotModel& model, control::RobotData& data, arm::Arm& arm,
                          const RetractOptions& options = {});

}  // namespace robus::scan
