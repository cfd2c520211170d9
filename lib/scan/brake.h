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

}  // namespace robus::scan
