#include "scan/scan_phases.h"

#include <algorithm>
#include <cstdio>
#include <cmath>

namespace robus::scan {

using control::Vector6d;
using control::Vector7d;
using Eigen::Matrix3d;
using Eigen::Vector3d;
using ForceVector = control::JerkLimitedFilter<1>::Vector;

const char* to_string(ScanPhase p) {
  switch (p) {
    case ScanPhase::kBias: return "bias";
    case ScanPhase::kMoveToStart: return "move";
    case ScanPhase::kApproach: return "approach";
    case ScanPhase::kForceRamp: return "force-ramp";
    case ScanPhase::kFollow: return "follow";
    case ScanPhase::kRelease: return "release";
    case ScanPhase::kRetract: return "retract";
    case ScanPhase::kDone: return "done";
  }
  return "?";
}

// --- the generators and the law -------------------------------------------------------------

MotionDrives::MotionDrives(double dt, const ScanConfig& c)
    : motion(dt, c.runner.pose_recenter_rad), joint_move(dt), force_cmd(dt), controller(c.gains, c.modulation) {
  const SafetyLimits& lim = c.safety;
  joint_move.set_limits(Vector7d::Constant(lim.max_joint_speed_rad_per_s),
                       Vector7d::Constant(lim.max_joint_accel_rad_per_s2),
                       Vector7d::Constant(lim.max_joint_jerk_rad_per_s3));
  force_cmd.set_limits(ForceVector::Constant(lim.force_rate_N_per_s), ForceVector::Constant(lim.force_accel_N_per_s2),
                      ForceVector::Constant(lim.force_jerk_N_per_s3));
  normal_limits(lim);
}

void MotionDrives::normal_limits(const SafetyLimits& lim) {
  motion.set_limits(lim.max_speed_m_per_s, lim.max_accel_m_per_s2, lim.max_jerk_m_per_s3,
                    lim.max_angular_speed_rad_per_s, lim.max_angular_accel_rad_per_s2, lim.max_angular_jerk_rad_per_s3);
}

void MotionDrives::approach_limits(const SafetyLimits& lim, const ContactOptions& co) {
  motion.set_limits(co.approach_speed_m_per_s, lim.max_accel_m_per_s2, lim.max_jerk_m_per_s3,
                    lim.max_angular_speed_rad_per_s, lim.max_angular_accel_rad_per_s2, lim.max_angular_jerk_rad_per_s3);
}

void MotionDrives::reseed(const control::RobotData& d, const Vector7d& dq) {
  const Vector6d v = d.J * dq;
  motion.seed(d.position, d.rotation, v.head<3>(), v.tail<3>());
}

// --- the machine ------------------------------------------------------------------------------

PhaseMachine::PhaseMachine(const control::RobotModel& model, const ScanConfig& config,
                           const ReferenceTrajectory& reference, const PreflightResult& preflight,
                           const PhantomFrame& frame, MotionDrives& drives, SafetyEventLog& events, double dt,
                           double t0)
    : model_(model),
      lim_(config.safety),
      co_(config.contact),
      ro_(config.runner),
      ref_(reference),
      preflight_(preflight),
      frame_(frame),
      drives_(drives),
      events_(events),
      dt_(dt),
      run_budget_s_(t0 + reference.duration() + config.runner.run_budget_margin_s),
      first_(reference.samples.front()),
      up_first_ph_(first_.orientation * Vector3d::UnitZ()),
      start_in_contact_(first_.contact),
      posture_target_(preflight.start_q),
      n_b_(-(frame.R_bp * up_first_ph_)),
      now_ref_(first_),
      move_data_(model.make_data()) {
  enter(ScanPhase::kBias, t0);
  for (int p = 1; p < 8; ++p) phase_start_s_[p] = -1.0;
}

void PhaseMachine::enter(ScanPhase p, double t) {
  phase_ = p;
  phase_start_s_[static_cast<int>(p)] = t;
  phase_deadline_ = t + budget_s(p);
}

double PhaseMachine::budget_s(ScanPhase p) const {
  switch (p) {
    case ScanPhase::kBias: return ro_.bias_budget_s;
    case ScanPhase::kMoveToStart: return ro_.move_budget_s;
    case ScanPhase::kApproach: return co_.max_approach_m / co_.approach_speed_m_per_s + ro_.approach_budget_margin_s;
    case ScanPhase::kRelease: return ro_.release_budget_s;
    case ScanPhase::kRetract: return ro_.retract_budget_s;
    default: return 1e300;  // the ramp has its own timeout, the follow its reference
  }
}

bool PhaseMachine::posture_direct() const {
  return phase_ == ScanPhase::kBias || (phase_ == ScanPhase::kMoveToStart && move_stage_ == 1);
}

const PhaseCommand& PhaseMachine::step(const PhaseSensing& s) {
  command_.force_N = 0.0;
  command_.want_contact = drives_.spec.in_contact;
  command_.direct_goal = false;
  phase_at_start_ = phase_;
  switch (phase_) {
    case ScanPhase::kBias: step_bias(s); break;
    case ScanPhase::kMoveToStart: step_move(s); break;
    case ScanPhase::kApproach: step_approach(s); break;
    case ScanPhase::kForceRamp: step_force_ramp(s); break;
    case ScanPhase::kFollow: step_follow(s); break;
    case ScanPhase::kRelease: step_release(s); break;
    case ScanPhase::kRetract: step_retract(); break;
    case ScanPhase::kDone: break;
  }
  return command_;
}

std::optional<ScanStop> PhaseMachine::complete(const PhaseSensing& s, const MotionStatus& m) {
  if (phase_ != phase_at_start_) return std::nullopt;  // completed in its step: the new phase starts next cycle
  bool completed = false;
  switch (phase_) {
    case ScanPhase::kMoveToStart:
      completed = complete_move(s, m);
      if (!completed)
        if (auto stop = detect_move_stall(s.t, m)) return stop;
      break;
    case ScanPhase::kApproach:
      if (auto stop = complete_approach(s, m)) return stop;
      break;
    case ScanPhase::kRetract: completed = complete_retract(s, m); break;
    default: break;  // bias, ramp, follow and release complete in their step
  }
  if (!completed && s.t > phase_deadline_) return timeout(s.t, m);
  return std::nullopt;
}

std::optional<ScanStop> PhaseMachine::timeout(double t, const MotionStatus& m) {
  events_.note(SafetyEventKind::kPhaseTimeout, t, static_cast<int>(phase_), m.settle_err_m, budget_s(phase_), true);
  return ScanStop{false, std::string("the ") + to_string(phase_) + " phase did not complete in " +
                             std::to_string(static_cast<int>(budget_s(phase_))) + " s (stage " +
                             std::to_string(move_stage_) + ", " + std::to_string(1e3 * m.settle_err_m) +
                             " mm from its target, moving at " + std::to_string(1e3 * m.speed_m_per_s) + " mm/s)"};
}

std::optional<ScanStop> PhaseMachine::watchdog(double t) {
  // A phase that never completes (a target the arm cannot settle on) must not run, and record,
  // forever. Noted as the stuck phase's timeout against the whole run's budget, so that the
  // session says why it ended.
  if (!(t > run_budget_s_)) return std::nullopt;
  const double t0 = phase_start_s_[static_cast<int>(ScanPhase::kBias)];
  events_.note(SafetyEventKind::kPhaseTimeout, t, static_cast<int>(phase_), t - t0, run_budget_s_ - t0, true);
  return ScanStop{false, std::string("the scan did not finish within ") + std::to_string(run_budget_s_) +
                             " s (stuck in phase " + to_string(phase_) +
                             (phase_ == ScanPhase::kMoveToStart ? ", stage " + std::to_string(move_stage_)
                                                                : std::string()) +
                             ")"};
}

// --- bias: hold still, average the F/T -------------------------------------------------------

void PhaseMachine::step_bias(const PhaseSensing& s) {
  if (bias_n_ == 0) {  // the first cycle: hold the pose at start
    hold_p_ = s.data.position;
    hold_R_ = s.data.rotation;
    drives_.reseed(s.data, s.js.dq);
  }
  command_.target_p = hold_p_;
  command_.target_R = hold_R_;
  posture_target_ = s.js.q;
  bias_sum_ += s.raw_force;
  if (++bias_n_ >= co_.ft_bias_samples) {
    ft_bias_ = bias_sum_ / bias_n_;
    enter_move(s);
  }
}

// --- move: lift, joint-space move at the clearance height, descend to the stand-off ----------

void PhaseMachine::enter_move(const PhaseSensing& s) {
  enter(ScanPhase::kMoveToStart, s.t);
  move_stage_ = 0;
  move_lift_ph_ = frame_.P * s.data.position;
  move_lift_ph_.y() = std::max(move_lift_ph_.y(), preflight_.clearance_y_m);
  move_R_ = s.data.rotation;
}

void PhaseMachine::step_move(const PhaseSensing& s) {
  if (move_stage_ == 0) {
    command_.target_p = frame_.B * move_lift_ph_;
    command_.target_R = move_R_;
    posture_target_ = s.js.q;
  } else if (move_stage_ == 1) {
    drives_.joint_move.update(preflight_.clearance_q);
    control::update(model_, move_data_, drives_.joint_move.position(), Vector7d::Zero());
    command_.target_p = move_data_.position;
    command_.target_R = move_data_.rotation;
    posture_target_ = drives_.joint_move.position();
    command_.direct_goal = true;
  } else {
    const Vector3d standoff_ph = first_.position + (start_in_contact_ ? co_.standoff_m : 0.0) * up_first_ph_;
    command_.target_p = frame_.B * standoff_ph;
    command_.target_R = frame_.R_bp * first_.orientation.toRotationMatrix();
    posture_target_ = preflight_.start_q;
  }
}

bool PhaseMachine::complete_move(const PhaseSensing& s, const MotionStatus& m) {
  if (move_stage_ == 0 && m.motion_done && m.settle_err_m < ro_.lift_settle_m) {
    move_stage_ = 1;
    drives_.joint_move.reset(s.js.q);
    return true;
  }
  if (move_stage_ == 1 && m.motion_done) {
    move_stage_ = 2;
    drives_.reseed(s.data, s.js.dq);
    return true;
  }
  // (At rest a few mm off the stand-off for a while: the motion law's steady-state error at this
  // posture, e.g. from the payload error; the approach starts from wherever the probe is.)
  if (move_stage_ == 2 && m.motion_done && m.speed_m_per_s < ro_.rest_speed_m_per_s &&
      (m.settle_err_m < ro_.standoff_settle_m ||
       (m.settle_err_m < ro_.standoff_settle_far_m && (settle_clock_ += dt_) > ro_.standoff_settle_s))) {
    posture_target_ = preflight_.start_q;
    if (start_in_contact_)
      enter_approach(s.t);
    else
      enter(ScanPhase::kFollow, s.t);
    return true;
  }
  return false;
}

std::optional<ScanStop> PhaseMachine::detect_move_stall(double t, const MotionStatus& m) {
  const double done_within = move_stage_ == 0 ? ro_.lift_settle_m : ro_.standoff_settle_far_m;
  const bool resting_off = move_stage_ != 1 && m.motion_done && m.speed_m_per_s < ro_.rest_speed_m_per_s &&
                           m.settle_err_m > done_within;
  stall_clock_ = resting_off ? stall_clock_ + dt_ : 0.0;
  if (stall_clock_ <= ro_.stall_detect_s) return std::nullopt;
  events_.note(SafetyEventKind::kPhaseTimeout, t, static_cast<int>(phase_), m.settle_err_m, done_within, true);
  // A tool the models do not carry pulls the task point down and tilts it; friction holds it
  // off in any direction: the message names the likelier first.
  const double sag_m = -m.offset_m.z();
  const char* tool = "is the tool mass configured (compensation.tool_mass_kg)";
  const char* friction = "does the joint friction exceed the controller's model (compensation.friction_model)";
  const bool sags = sag_m > 0.3 * m.settle_err_m;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "the move to the start cannot converge: the arm %s %.1f mm from its target (%.1f mm below it) at rest "
                "for %.1f s (stage %d): %s, %s, or is the disturbance observer off (compensation.disturbance_observer)?",
                sags ? "sags" : "rests", 1e3 * m.settle_err_m, 1e3 * sag_m, stall_clock_, move_stage_,
                sags ? tool : friction, sags ? friction : tool);
  return ScanStop{false, buf};
}

// --- approach: down the probe axis until the contact threshold -------------------------------

void PhaseMachine::enter_approach(double t) {
  enter(ScanPhase::kApproach, t);
  drives_.approach_limits(lim_, co_);
}

void PhaseMachine::step_approach(const PhaseSensing& s) {
  command_.target_p = frame_.B * Vector3d(first_.position - co_.max_approach_m * up_first_ph_);
  command_.target_R = frame_.R_bp * first_.orientation.toRotationMatrix();
  if (s.f_s.dot(n_b_) >= co_.contact_threshold_N) enter_force_ramp(s);
}

std::optional<ScanStop> PhaseMachine::complete_approach(const PhaseSensing& s, const MotionStatus& m) {
  if (!m.motion_done) return std::nullopt;  // still descending
  events_.note(SafetyEventKind::kNoContact, s.t, -1, co_.max_approach_m, co_.contact_threshold_N, true);
  return ScanStop{false, "no contact within " + std::to_string(1e3 * co_.max_approach_m) + " mm below the first pose"};
}

// --- force ramp: contact along the first normal, the force from the sensed one to F_d --------

void PhaseMachine::enter_force_ramp(const PhaseSensing& s) {
  command_.want_contact = true;
  enter(ScanPhase::kForceRamp, s.t);
  drives_.normal_limits(lim_);
  drives_.reseed(s.data, s.js.dq);
  drives_.force_cmd.reset(ForceVector::Constant(s.f_s.dot(n_b_)));
  drives_.controller.reset_integrator();
  phase_clock_ = 0.0;
}

void PhaseMachine::step_force_ramp(const PhaseSensing& s) {
  track_reference(s, 0.0);
  phase_clock_ += dt_;
  const bool settled = drives_.force_cmd.remaining_time() <= 0.0 &&
                       std::abs(s.f_s.dot(n_b_) - drives_.force_cmd.position()[0]) < co_.settle_force_tolerance_N;
  if (settled || phase_clock_ > ro_.force_ramp_timeout_s + now_ref_.force_N / lim_.force_rate_N_per_s)
    enter(ScanPhase::kFollow, s.t);
}

// --- follow: the reference in time -----------------------------------------------------------

void PhaseMachine::step_follow(const PhaseSensing& s) {
  tau_follow_ += dt_;
  track_reference(s, tau_follow_);
  if (tau_follow_ >= ref_.duration()) enter(ScanPhase::kRelease, s.t);
}

// The reference sample at reference_t as this cycle's target, normal, posture and force; contact
// left and found again where a replayed expert lifted off and touched down.
void PhaseMachine::track_reference(const PhaseSensing& s, double reference_t) {
  now_ref_ = ref_.sample(reference_t, ref_cursor_);
  command_.target_p = frame_.B * now_ref_.position;
  command_.target_R = frame_.R_bp * now_ref_.orientation.toRotationMatrix();
  n_b_ = frame_.R_bp * now_ref_.normal;
  posture_target_ = posture_at(preflight_.postures, tau_follow_, posture_cursor_);
  if (now_ref_.contact) {
    if (!drives_.spec.in_contact && s.f_s.dot(n_b_) >= co_.contact_threshold_N) {
      command_.want_contact = true;  // touched down again (replay)
      drives_.force_cmd.reset(ForceVector::Constant(s.f_s.dot(n_b_)));
      drives_.controller.reset_integrator();
    }
    command_.force_N = now_ref_.force_N;
  } else if (drives_.spec.in_contact) {
    command_.want_contact = false;  // the expert lifted off
    drives_.reseed(s.data, s.js.dq);
  }
}

// --- release: the force down to the contact threshold ----------------------------------------

void PhaseMachine::step_release(const PhaseSensing& s) {
  command_.force_N = co_.contact_threshold_N;
  if (!drives_.spec.in_contact || drives_.force_cmd.position()[0] <= co_.contact_threshold_N + 1e-6) enter_retract(s);
}

// --- retract: lift along the normal, to rest -------------------------------------------------

void PhaseMachine::enter_retract(const PhaseSensing& s) {
  command_.want_contact = false;
  enter(ScanPhase::kRetract, s.t);
  drives_.reseed(s.data, s.js.dq);
  hold_p_ = s.data.position - co_.retract_m * n_b_;
  hold_R_ = s.data.rotation;
}

void PhaseMachine::step_retract() {
  command_.target_p = hold_p_;
  command_.target_R = hold_R_;
}

bool PhaseMachine::complete_retract(const PhaseSensing& s, const MotionStatus& m) {
  if (!(m.motion_done && m.speed_m_per_s < ro_.rest_speed_m_per_s)) return false;
  enter(ScanPhase::kDone, s.t);
  return true;
}

}  // namespace robus::scan
