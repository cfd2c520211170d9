#pragma once
// The scan session runner: a reference (planned sweep or expert replay), the unified
// motion/force controller and an arm, in one 1 kHz loop with the safety layer around it, and
// the recording of everything as a robus session. docs/scan-runner.md describes it whole.
//
// One cycle, in this order (ScanRunner::run's loop):
//   sensors      scan/sensor_checks.h: non-finite or stale joint state and F/T, joint position
//                margin, joint velocity cap; then the whole run's time budget (watchdog);
//   kinematics   the robot model at the joint state, the F/T on the tissue (bias removed), and
//                outside the bias phase the force stop;
//   phase step   scan/scan_phases.h: the phase's target of this cycle (bias -> move -> approach
//                -> force ramp -> follow -> release -> retract -> done), its entry and the
//                completions it decides on the sensing alone;
//   posture      the null-space posture target through a slow jerk-limited generator;
//   contact spec contact along the phase's normal or free space;
//   shaping      scan/command_shaping.h: the target projected into the workspace box, the pose
//                (or joint-space) generator, the force command capped and interpolated; after
//                the law, the soft joint-velocity limit and the torque saturation;
//   law          the unified controller (control/unified_controller.h);
//   completion   the phase completions that depend on this cycle's motion, the phase budgets;
//   statistics   scan/tracking_statistics.h, in the follow phase;
//   recording    scan/scan_recording.h, at the record rate, and every new frame of the image source;
//                both also to the observer (scan/scan_observer.h), if there is one;
//   command      the torque to the arm, progress, the next cycle.
//
// Safety: motion commands through jerk-limited generators (velocity, acceleration, jerk) and
// projected into the workspace box; the force command interpolated (rate, acceleration, jerk)
// and saturated at the cap; torques saturated at a fraction of the URDF effort; joint position
// and velocity limits, sensed force, stale or non-finite sensor data stop the arm (exit 3),
// which then brakes to rest if its joint state can be trusted, and the recording up to the stop
// is kept. A phase that cannot complete in its budget ends the scan (a runtime failure). The
// cycle allocates nothing: buffers are reserved for the expected duration before the loop.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "arm/arm_interface.h"
#include "arm/image_source.h"
#include "control/robot_model.h"
#include "io/session.h"
#include "scan/preflight.h"
#include "scan/scan_observer.h"
#include "scan/reference_trajectory.h"
#include "scan/safety.h"
#include "scan/scan_config.h"
#include "scan/scan_phases.h"
#include "scan/tracking_statistics.h"

namespace robus::scan {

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
  // ... in the move to the start (the free-space transit, joint-space or Cartesian): a press
  // there is the arm's links or probe meeting the patient off the planned path.
  double peak_move_force_N = 0.0;
  double wall_s = 0.0;
  AxisStatistics position_error_m, orientation_error_deg, force_error_N, force_error_nominal_N;
  double phase_start_s[8] = {};
  std::size_t images = 0;
  double retracted_m = 0.0;     // after a safety stop in contact: how far the probe was lifted off
};

// What a run takes besides the arm.
struct ScanRunOptions {
  const arm::ImageSource* images = nullptr;  // frames to record (null: none)
  ScanObserver* observer = nullptr;          // sees the recorded samples and frames (null: none)
  std::function<void(const ScanProgress&)> progress;
};

class ScanRunner {
 public:
  ScanRunner(const control::RobotModel& model, const ScanConfig& config, const ReferenceTrajectory& reference,
             const PreflightResult& preflight);
  // Run until done, a safety stop or a runtime failure; never throws for those (the result says
  // which), so the recording always survives, nor for an arm that fails to start or right after
  // it (kArmFailure, an empty session; an arm whose start() failed is never commanded). `progress` is called every
  // runner.progress_every_cycles cycles (by default 100: 10 times per arm second at 1 kHz).
  ScanResult run(arm::Arm& arm, const std::function<void(const ScanProgress&)>& progress = {});
  // The same, recording the frames of `images` as they come (null: no images).
  ScanResult run(arm::Arm& arm, const arm::ImageSource* images,
                 const std::function<void(const ScanProgress&)>& progress = {});
  // The same with everything a run can take: images, an observer watching it live, progress.
  ScanResult run(arm::Arm& arm, const ScanRunOptions& options);

 private:
  const control::RobotModel& model_;
  const ScanConfig& config_;
  const ReferenceTrajectory& ref_;
  const PreflightResult& preflight_;
};

// {"bias": t, "move": t, ...}: when each phase started (arm clock, s; -1 = never).
nlohmann::json phase_start_json(const ScanResult& result);

// The summary JSON (schema: schemas/scan-summary.schema.json).
nlohmann::json scan_summary_json(const ScanResult& result, const ReferenceTrajectory& reference,
                                 const ScanConfig& config);

}  // namespace robus::scan
