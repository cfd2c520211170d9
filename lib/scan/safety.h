#pragma once
// The safety layer's vocabulary: the events it reports (into the summary and the session),
// the log that merges repeats of the non-stopping ones, and the per-joint caps it derives from
// the URDF limits and the configuration's SafetyLimits. Used by the sensor checks
// (scan/sensor_checks.h), the command shaping (scan/command_shaping.h), the phases
// (scan/scan_phases.h) and the runner.
#include <vector>

#include <nlohmann/json.hpp>

#include "control/robot_model.h"
#include "scan/scan_config.h"

namespace robus::scan {

enum class SafetyEventKind : int {
  kWorkspaceProjection,    // a motion command was projected into the workspace box
  kForceCommandSaturated,  // the desired force was saturated at the cap
  kTorqueSaturated,        // a joint torque was saturated at its effort limit
  kForceStop,              // sensed force above the stop threshold
  kJointPositionStop,      // a joint came within the margin of its limit
  kJointVelocityStop,      // a joint exceeded its velocity limit fraction
  kStaleSensor,            // F/T or joint state did not update in time
  kNonFiniteSensor,        // NaN or infinite joint state or F/T
  kCommandRefused,         // the arm refused a command
  kNoContact,              // the approach found no contact
  kPhaseTimeout,           // a phase did not complete in its time budget (the arm could not settle),
                           // or the whole run not in its budget
  kArmFailure,             // the arm (its transport) failed: an exception other than a safety stop
  kImageLoss,              // the image source stopped delivering frames
  kArmStop,                // the arm refused to go on (SafetyStop): its driver holds it, commands
                           // applied too late, deadlines missed beyond the budget
};
const char* to_string(SafetyEventKind kind);

struct SafetyEvent {
  double t_s = 0.0;
  SafetyEventKind kind = SafetyEventKind::kWorkspaceProjection;
  int index = -1;        // joint or axis, -1 if none
  double value = 0.0;    // what was seen
  double limit = 0.0;    // the limit it met
  bool stop = false;     // the scan stopped here
  int count = 1;         // repeats of a non-stopping event merged into this one
};
nlohmann::json safety_event_json(const SafetyEvent& event);

// The events of one run, in the order of their first occurrence. A non-stopping event is
// merged into the first one of its kind (its count grows; time, value and limit stay those of
// the first), so that a limit touched every cycle does not grow the list; a stopping event is
// always appended. Allocation-free once the vector has its reserve (a run has at most one
// non-stopping entry per kind and one stopping entry).
class SafetyEventLog {
 public:
  explicit SafetyEventLog(std::vector<SafetyEvent>& events) : events_(events) {}
  void note(const SafetyEvent& event);
  void note(SafetyEventKind kind, double t, int index, double value, double limit, bool stop) {
    note(SafetyEvent{t, kind, index, value, limit, stop, 1});
  }

 private:
  std::vector<SafetyEvent>& events_;
};

// Per-joint caps of the safety layer (chain order). A limit the URDF does not give (effort or
// velocity 0, a continuous joint) becomes 1e9, i.e. no cap.
struct JointCaps {
  control::Vector7d torque;    // |tau| saturation: torque_fraction * effort
  control::Vector7d velocity;  // |dq| stop: joint_velocity_fraction * velocity limit
  control::Vector7d lower;     // q stop below: lower limit + joint_position_margin_rad
  control::Vector7d upper;     // q stop above: upper limit - joint_position_margin_rad
};
JointCaps joint_caps(const control::RobotModel& model, const SafetyLimits& limits);

}  // namespace robus::scan
