#pragma once
// The scan session runner: a reference (planned sweep or expert replay), the unified
// motion/force controller and an arm, in one 1 kHz loop with the safety layer around it, and
// the recording of everything as a robus session.
//
// Phases: bias (F/T zeroed at rest) -> move to the stand-off above the first pose (free space,
// jerk-limited) -> approach along the probe axis until the contact threshold -> ramp the force
// to F_d -> follow the reference (contact specification from its normal, force modulation;
// free space where a replayed expert lifted off) -> release the force -> retract -> done.
//
// Safety: motion commands through jerk-limited generators (velocity, acceleration, jerk) and
// projected into the workspace box; the force command interpolated (rate, acceleration, jerk)
// and saturated at the cap; torques saturated at a fraction of the URDF effort; joint position
// and velocity limits, sensed force, stale or non-finite sensor data stop the arm (exit 3) and
// the recording up to the stop is kept. The cycle allocates nothing: buffers are reserved for
// the expected duration before the loop starts.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "arm/arm_interface.h"
#include "control/robot_model.h"
#include "io/session.h"
#include "scan/preflight.h"
#include "scan/reference_trajectory.h"
#include "scan/scan_config.h"

namespace robus::scan {

enum class ScanPhase : int { kBias = 0, kMoveToStart, kApproach, kForceRamp, kFollow, kRelease, kRetract, kDone };
const char* to_string(ScanPhase phase);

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
  kPhaseTimeout,           // a phase did not complete in its time budget (the arm could not settle)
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

// Per-axis (phantom x, y, z) error statistics of the follow phase.
struct AxisStatistics {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  Eigen::Vector3d p95 = Eigen::Vector3d::Zero();
  std::size_t samples = 0;
};

struct ScanProgress {
  ScanPhase phase = ScanPhase::kBias;
  double t_s = 0.0;             // arm clock
  double fraction = 0.0;        // of the reference followed
  int leg = 0, legs = 1;
  double force_N = 0.0;         // sensed force along n
  double desired_force_N = 0.0;
  double position_error_m = 0.0;
};

struct ScanResult {
  io::Session session;
  std::vector<SafetyEvent> events;
  bool completed = false;       // reached kDone
  bool safety_stop = false;     // stopped by a safety check (exit 3)
  std::string stop_reason;      // why it stopped (safety or runtime failure)
  double duration_s = 0.0;      // arm clock, whole run
  double follow_duration_s = 0.0;
  std::size_t cycles = 0;
  double peak_force_N = 0.0;    // largest sensed force magnitude after the bias was taken
  double wall_s = 0.0;
  AxisStatistics position_error_m, orientation_error_deg, force_error_N, force_error_nominal_N;
  double phase_start_s[8] = {};
  std::size_t images = 0;
};

class ScanRunner {
 public:
  ScanRunner(const control::RobotModel& model, const ScanConfig& config, const ReferenceTrajectory& reference,
             const PreflightResult& preflight);
  // Run until done, a safety stop or a runtime failure; never throws for those (the result says
  // which), so the recording always survives. `progress` is called about 10 times per arm second.
  ScanResult run(arm::Arm& arm, const std::function<void(const ScanProgress&)>& progress = {});

 private:
  const control::RobotModel& model_;
  const ScanConfig& config_;
  const ReferenceTrajectory& ref_;
  const PreflightResult& preflight_;
};

// The summary JSON (schema: schemas/scan-summary.schema.json).
nlohmann::json scan_summary_json(const ScanResult& result, const ReferenceTrajectory& reference,
                                 const ScanConfig& config);

}  // namespace robus::scan
