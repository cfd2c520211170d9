#include "scan/sensor_checks.h"

#include <cmath>
#include <utility>

namespace robus::scan {

namespace {

SensorCheck stop(double t, SafetyEventKind kind, int index, double value, double limit, std::string message,
                 bool joint_state_trusted = true) {
  SensorCheck r;
  r.ok = false;
  r.event = SafetyEvent{t, kind, index, value, limit, true, 1};
  r.message = std::move(message);
  r.joint_state_trusted = joint_state_trusted;
  return r;
}

}  // namespace

SensorCheck check_sensors(const arm::JointState& js, const arm::ForceTorque& ft, double previous_state_t,
                          const JointCaps& caps, const SafetyLimits& lim) {
  const double t = js.t;
  if (!js.q.allFinite() || !js.dq.allFinite())
    return stop(t, SafetyEventKind::kNonFiniteSensor, -1, 0, 0, "non-finite joint state", false);
  if (!ft.valid || !ft.force.allFinite() || !ft.torque.allFinite())
    return stop(t, SafetyEventKind::kNonFiniteSensor, -1, 0, 0, "the F/T sensor reports non-finite or invalid data");
  if (t - ft.t > lim.stale_sensor_s)
    return stop(t, SafetyEventKind::kStaleSensor, -1, t - ft.t, lim.stale_sensor_s,
                "the F/T reading is " + std::to_string(1e3 * (t - ft.t)) + " ms old");
  // (A joint state that does not advance may be a stuck driver: its velocities cannot be braked on.)
  if (previous_state_t >= 0.0 && !(t > previous_state_t))
    return stop(t, SafetyEventKind::kStaleSensor, -1, 0.0, lim.stale_sensor_s, "the joint state did not advance",
                false);
  for (int i = 0; i < 7; ++i) {
    if (js.q[i] < caps.lower[i] || js.q[i] > caps.upper[i])
      return stop(t, SafetyEventKind::kJointPositionStop, i, js.q[i],
                  js.q[i] < caps.lower[i] ? caps.lower[i] : caps.upper[i],
                  "joint " + std::to_string(i + 1) + " came within the margin of its limit");
    if (std::abs(js.dq[i]) > caps.velocity[i])
      return stop(t, SafetyEventKind::kJointVelocityStop, i, js.dq[i], caps.velocity[i],
                  "joint " + std::to_string(i + 1) + " exceeded its velocity limit");
  }
  return {};
}

SensorCheck check_sensed_force(double force_N, double t, const SafetyLimits& lim) {
  if (force_N > lim.force_stop_N)
    return stop(t, SafetyEventKind::kForceStop, -1, force_N, lim.force_stop_N, "sensed force above the stop threshold");
  return {};
}

}  // namespace robus::scan
