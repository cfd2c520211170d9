#include "scan/safety.h"

namespace robus::scan {

const char* to_string(SafetyEventKind k) {
  switch (k) {
    case SafetyEventKind::kWorkspaceProjection: return "workspace_projection";
    case SafetyEventKind::kForceCommandSaturated: return "force_command_saturated";
    case SafetyEventKind::kTorqueSaturated: return "torque_saturated";
    case SafetyEventKind::kForceStop: return "force_stop";
    case SafetyEventKind::kJointPositionStop: return "joint_position_stop";
    case SafetyEventKind::kJointVelocityStop: return "joint_velocity_stop";
    case SafetyEventKind::kStaleSensor: return "stale_sensor";
    case SafetyEventKind::kNonFiniteSensor: return "non_finite_sensor";
    case SafetyEventKind::kCommandRefused: return "command_refused";
    case SafetyEventKind::kNoContact: return "no_contact";
    case SafetyEventKind::kPhaseTimeout: return "phase_timeout";
    case SafetyEventKind::kArmFailure: return "arm_failure";
    case SafetyEventKind::kImageLoss: return "image_loss";
    case SafetyEventKind::kArmStop: return "arm_stop";
  }
  return "?";
}

nlohmann::json safety_event_json(const SafetyEvent& e) {
  nlohmann::json j = {{"t_s", e.t_s}, {"kind", to_string(e.kind)}, {"stop", e.stop}, {"value", e.value},
                      {"limit", e.limit}, {"count", e.count}};
  if (e.index >= 0) j["index"] = e.index;
  return j;
}

void SafetyEventLog::note(const SafetyEvent& event) {
  if (!event.stop)
    for (auto& e : events_)
      if (e.kind == event.kind && !e.stop) {
        ++e.count;
        return;
      }
  events_.push_back(event);
}

JointCaps joint_caps(const control::RobotModel& model, const SafetyLimits& lim) {
  JointCaps c;
  for (int i = 0; i < 7; ++i) {
    const auto& l = model.joint_limits()[i];
    c.torque[i] = l.effort > 0 ? lim.torque_fraction * l.effort : 1e9;
    c.velocity[i] = l.velocity > 0 ? lim.joint_velocity_fraction * l.velocity : 1e9;
    c.lower[i] = l.continuous ? -1e9 : l.lower + lim.joint_position_margin_rad;
    c.upper[i] = l.continuous ? 1e9 : l.upper - lim.joint_position_margin_rad;
  }
  return c;
}

}  // namespace robus::scan
