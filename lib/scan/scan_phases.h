#pragma once
// The phases of a scan as one state machine. Each phase has, in one place (PhaseMachine's
// enter_X / step_X / complete_X, in this order in scan_phases.cpp):
//   entry     what changes when the phase starts (generator limits, seeds, the force filter);
//   step      its target of this cycle, from this cycle's sensing (before the generators step);
//   complete  the conditions that end it, either in the step itself (on the sensing alone) or
//             after the generators stepped (on whether the motion reached its target), and
//             the next phase.
// A phase that does not complete within its time budget (RunnerOptions) ends the scan with a
// kPhaseTimeout stop (a runtime failure: the arm could not settle); the follow is bounded by
// its reference and the force ramp by its own timeout instead.
//
//   bias      hold the pose at start; average the F/T over contact.ft_bias_samples readings.
//             Complete after the last sample: the bias is taken -> move.
//   move      three stages, so that the probe does not sweep through the body:
//             0 lift straight up (phantom y) to the preflight's clearance height, through the
//               pose generator; -> 1 when the generator is on target and the probe within
//               runner.lift_settle_m of it;
//             1 a jerk-limited joint-space move to the preflight's configuration above the
//               stand-off at that height, its forward kinematics commanded directly as the
//               task goal (a straight joint path stays inside the limits and on the branch
//               that reaches the path, where a Cartesian one may wind a joint into its limit);
//               -> 2 when the joint move has no time left;
//             2 descend to the stand-off (contact.standoff_m above the first pose along the
//               probe axis; the first pose itself when the reference starts out of contact)
//               through the pose generator; complete when on target, at rest
//               (runner.rest_speed_m_per_s) and within runner.standoff_settle_m, or within
//               runner.standoff_settle_far_m for runner.standoff_settle_s at rest (the motion
//               law's steady-state error at this posture, e.g. from a payload error)
//               -> approach (the reference starts in contact) or follow.
//   approach  descend along the probe axis at contact.approach_speed_m_per_s toward
//             contact.max_approach_m below the first pose. Complete when the force along n
//             reaches contact.contact_threshold_N -> force ramp; the generator reaching the
//             end of the travel first is a kNoContact stop (runtime failure).
//   ramp      contact specification along the first pose's normal, the force command ramped
//             from the sensed force to F_d through the jerk-limited force filter. Complete when
//             the filter is done and the sensed force within contact.settle_force_tolerance_N
//             of the command, or after runner.force_ramp_timeout_s + F_d / force rate -> follow.
//   follow    the reference in time: its pose, its normal (contact specification) and force,
//             the preflight's posture; where a replayed expert lifted off, free space (and
//             contact again once the sensed force reaches the threshold). Complete at the end
//             of the reference -> release.
//   release   the force command down to the contact threshold. Complete when it is there (or
//             contact was already left) -> retract, free space.
//   retract   lift contact.retract_m along the normal. Complete when the generator is on
//             target and the probe at rest -> done.
#include <optional>
#include <string>

#include <Eigen/Geometry>

#include "arm/arm_interface.h"
#include "control/pose_generator.h"
#include "control/robot_model.h"
#include "control/trajectory_generator.h"
#include "control/unified_controller.h"
#include "scan/phantom_frame.h"
#include "scan/preflight.h"
#include "scan/reference_trajectory.h"
#include "scan/safety.h"
#include "scan/scan_config.h"

namespace robus::scan {

enum class ScanPhase : int { kBias = 0, kMoveToStart, kApproach, kForceRamp, kFollow, kRelease, kRetract, kDone };
const char* to_string(ScanPhase phase);

// Why a scan ended before kDone (the runner's result).
struct ScanStop {
  bool safety = false;  // a safety stop (exit 3), else a runtime failure
  std::string reason;
};

// The generators and the law that the phases drive and the runner's cycle steps: owned by the
// runner, shared with the phases (which change their limits, seed and reset them on entry).
struct MotionDrives {
  MotionDrives(double dt, const ScanConfig& config);
  control::PoseGenerator motion;               // the task pose, through its jerk-limited generator
  control::JerkLimitedFilter<7> joint_move;    // the joint-space move of the move phase's stage 1
  control::JerkLimitedFilter<1> force_cmd;     // the force command's interpolation
  control::UnifiedController controller;
  control::TaskSpecification spec = control::free_space_specification();

  // The pose generator's limits: safety.max_* (normal), or the approach speed (approach).
  void normal_limits(const SafetyLimits& limits);
  void approach_limits(const SafetyLimits& limits, const ContactOptions& contact);
  // The pose generator restarted at the task pose and velocity of `data` (J dq).
  void reseed(const control::RobotData& data, const control::Vector7d& dq);
};

// This cycle's sensing, as a phase sees it.
struct PhaseSensing {
  double t;                           // the joint state's time (the arm's clock)
  const arm::JointState& js;
  const Eigen::Vector3d& raw_force;   // F/T force, sensor frame, bias not removed
  const control::RobotData& data;     // kinematics at js
  const Eigen::Vector3d& f_s;         // force on the tissue, base frame, bias removed
};

// What the phase asks of this cycle (base frame).
struct PhaseCommand {
  Eigen::Vector3d target_p = Eigen::Vector3d::Zero();      // task position target (kept across cycles)
  Eigen::Matrix3d target_R = Eigen::Matrix3d::Identity();  // task orientation target (kept across cycles)
  double force_N = 0.0;        // desired force along n (0 unless the phase asks for one)
  bool want_contact = false;   // the contact specification (along the machine's normal) or free space
  bool direct_goal = false;    // the target is the task goal itself (no pose generator)
};

// How the motion went this cycle, after the generators stepped.
struct MotionStatus {
  bool motion_done = false;  // the generator (pose or joint move) is on its target
  double settle_err_m = 0.0;  // |task position - target|
  double speed_m_per_s = 0.0;  // task-point speed
  Eigen::Vector3d offset_m = Eigen::Vector3d::Zero();  // task position - target (base frame)
};

class PhaseMachine {
 public:
  // Starts in bias at t0 (the phase start times of the others are -1 until they start).
  PhaseMachine(const control::RobotModel& model, const ScanConfig& config, const ReferenceTrajectory& reference,
               const PreflightResult& preflight, const PhantomFrame& frame, MotionDrives& drives,
               SafetyEventLog& events, double dt, double t0);

  // The current phase's step (it may complete the phase on the sensing alone and enter the next).
  const PhaseCommand& step(const PhaseSensing& s);
  // The completions that depend on the motion of this cycle, for a phase that did not change in
  // this cycle's step, then its time budget. A stop (no contact, phase timeout) is returned.
  std::optional<ScanStop> complete(const PhaseSensing& s, const MotionStatus& m);
  // The whole run's budget (reference duration + runner.run_budget_margin_s): a runtime
  // failure past it, whatever the phase, noted as kPhaseTimeout of the phase it is stuck in
  // (value: the time since the start, limit: the run's budget, s).
  std::optional<ScanStop> watchdog(double t);

  ScanPhase phase() const { return phase_; }
  // The null-space posture is commanded directly (bias: the posture at start; the joint-space
  // move) rather than through the posture generator.
  bool posture_direct() const;
  const control::Vector7d& posture_target() const { return posture_target_; }
  const Eigen::Vector3d& normal_b() const { return n_b_; }          // contact normal, base frame
  const ReferenceSample& reference() const { return now_ref_; }     // the reference sample in use
  double follow_time() const { return tau_follow_; }                // reference time followed (s)
  const Eigen::Vector3d& ft_bias() const { return ft_bias_; }       // F/T force bias (sensor frame)
  const double* phase_start_s() const { return phase_start_s_; }    // per ScanPhase, -1: never started

 private:
  void enter(ScanPhase p, double t);
  double budget_s(ScanPhase p) const;
  std::optional<ScanStop> timeout(double t, const MotionStatus& m);

  void step_bias(const PhaseSensing& s);
  void enter_move(const PhaseSensing& s);
  void step_move(const PhaseSensing& s);
  bool complete_move(const PhaseSensing& s, const MotionStatus& m);
  // The lift or the descent resting off its reached target for runner.stall_detect_s: a stop
  // whose message names the likely cause.
  std::optional<ScanStop> detect_move_stall(double t, const MotionStatus& m);
  void enter_approach(double t);
  void step_approach(const PhaseSensing& s);
  std::optional<ScanStop> complete_approach(const PhaseSensing& s, const MotionStatus& m);
  void enter_force_ramp(const PhaseSensing& s);
  void step_force_ramp(const PhaseSensing& s);
  void step_follow(const PhaseSensing& s);
  void track_reference(const PhaseSensing& s, double reference_t);
  void step_release(const PhaseSensing& s);
  void enter_retract(const PhaseSensing& s);
  void step_retract();
  bool complete_retract(const PhaseSensing& s, const MotionStatus& m);

  const control::RobotModel& model_;
  const SafetyLimits& lim_;
  const ContactOptions& co_;
  const RunnerOptions& ro_;
  const ReferenceTrajectory& ref_;
  const PreflightResult& preflight_;
  const PhantomFrame& frame_;
  MotionDrives& drives_;
  SafetyEventLog& events_;
  const double dt_;
  const double run_budget_s_;

  // The reference's start.
  const ReferenceSample& first_;
  const Eigen::Vector3d up_first_ph_;  // the first pose's probe axis (phantom frame)
  const bool start_in_contact_;

  ScanPhase phase_ = ScanPhase::kBias;
  ScanPhase phase_at_start_ = ScanPhase::kBias;  // of this cycle
  double phase_start_s_[8] = {};
  double phase_deadline_ = 0.0;
  PhaseCommand command_;
  control::Vector7d posture_target_;
  Eigen::Vector3d n_b_;
  ReferenceSample now_ref_;
  // bias
  Eigen::Vector3d bias_sum_ = Eigen::Vector3d::Zero(), ft_bias_ = Eigen::Vector3d::Zero();
  int bias_n_ = 0;
  Eigen::Vector3d hold_p_ = Eigen::Vector3d::Zero();  // the pose held (bias) or retracted to (retract)
  Eigen::Matrix3d hold_R_ = Eigen::Matrix3d::Identity();
  // move
  int move_stage_ = 0;                               // 0 lift, 1 joint-space move, 2 descend
  Eigen::Vector3d move_lift_ph_ = Eigen::Vector3d::Zero();  // lift target (phantom frame)
  Eigen::Matrix3d move_R_ = Eigen::Matrix3d::Identity();
  control::RobotData move_data_;                     // forward kinematics of the joint-space move
  double settle_clock_ = 0.0;                        // time at rest near the stand-off
  double stall_clock_ = 0.0;                         // time at rest off a reached target
  // ramp, follow
  double phase_clock_ = 0.0;                         // time in the force ramp
  double tau_follow_ = 0.0;
  std::size_t ref_cursor_ = 0, posture_cursor_ = 0;
};

}  // namespace robus::scan
