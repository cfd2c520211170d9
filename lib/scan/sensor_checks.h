#pragma once
// The sensor checks of the scan cycle, before anything is computed from the readings. Each
// returns a result instead of throwing: the runner notes the event and stops the arm (exit 3),
// braking only when the joint state is still trustworthy.
//
// check_sensors, in this order (the first failure is reported):
//   1. non-finite joint position or velocity       -> kNonFiniteSensor (joint state untrusted)
//   2. F/T reading invalid or non-finite           -> kNonFiniteSensor
//   3. F/T reading older than stale_sensor_s       -> kStaleSensor
//   4. joint state time not past the previous one  -> kStaleSensor (joint state untrusted)
//   5. per joint, 1..7: within joint_position_margin_rad of a limit -> kJointPositionStop,
//      then |dq| above joint_velocity_fraction of the URDF limit    -> kJointVelocityStop
// check_sensed_force (after the F/T bias and the kinematics, outside the bias phase):
//   |F_s| above force_stop_N                       -> kForceStop
#include <string>

#include "arm/arm_interface.h"
#include "scan/safety.h"
#include "scan/scan_config.h"

namespace robus::scan {

struct SensorCheck {
  bool ok = true;
  SafetyEvent event;                // the stopping event (when !ok)
  std::string message;              // the stop reason (when !ok)
  bool joint_state_trusted = true;  // false: do not brake on this joint state
};

// previous_state_t: the joint state time of the previous cycle, negative on the first cycle.
SensorCheck check_sensors(const arm::JointState& js, const arm::ForceTorque& ft, double previous_state_t,
                          const JointCaps& caps, const SafetyLimits& limits);

// force_N: the magnitude of the sensed force on the tissue (bias removed).
SensorCheck check_sensed_force(double force_N, double t, const SafetyLimits& limits);

}  // namespace robus::scan
