#include "scan/scan_runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <optional>

#include "io/json_util.h"
#include "control/unified_controller.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "scan/brake.h"
#include "scan/command_shaping.h"
#include "scan/scan_recording.h"
#include "scan/sensor_checks.h"

namespace robus::scan {

namespace {

using control::Vector7d;
using Eigen::Vector3d;

Vector7d effort_limits(const control::RobotModel& model) {
  Vector7d e;
  for (int i = 0; i < 7; ++i) e[i] = model.joint_limits()[i].effort;
  return e;
}

// One run of the loop: everything the cycles share, set up before the first one (the buffers
// reserved, the generators seeded, the phases in bias).
class ScanLoop {
 public:
  ScanLoop(const control::RobotModel& model, const ScanConfig& config, const ReferenceTrajectory& reference,
           const PreflightResult& preflight, arm::Arm& arm, const ScanRunOptions& options,
           std::vector<SafetyEvent>& events);

  ScanPhase phase() const { return phases_.phase(); }
  // One control cycle (sensors -> ... -> command, scan_runner.h); a stop ends the run.
  std::optional<ScanStop> cycle(const std::function<void(const ScanProgress&)>& progress);
  // After a stop: brake to rest (at least runner.brake_min_cycles) if the joint state can be trusted.
  // True when the arm came to rest.
  bool brake_if_trusted();
  // After a stop at rest in contact, when the arm still takes commands and the stop was not one
  // of motion (joint limits) or of the arm itself: lift the probe off by contact.retract_m.
  double retract_if_possible(SafetyEventKind stop_kind, ScanPhase stop_phase);
  // The result's figures (everything but the stop, wall time and session).
  void finish(ScanResult& result);
  const Recorder& recorder() const { return rec_; }
  double last_time_s() const { return last_t_; }  // the arm clock of the last joint state read

 private:
  std::optional<ScanStop> stop_on(const SensorCheck& check);
  void note(const ShapingEvents& events);
  void step_posture();
  void step_contact_specification(bool want_contact);
  bool step_motion(const PhaseCommand& command, double t);
  void step_force(double force_N, double t);
  void step_recording(double t, const Vector3d& f_s, const Vector3d& t_s, const arm::JointState& js,
                      const ShapedTorque& tau, const control::ControlOutput& out, const TrackingErrors& errors);
  Eigen::Isometry3d probe_in_base() const;
  std::optional<ScanStop> check_image_stream(double t);
  void report_progress(const std::function<void(const ScanProgress&)>& progress, double t, const Vector3d& f_s);

  const control::RobotModel& model_;
  const ScanConfig& config_;
  const SafetyLimits& lim_;
  const ReferenceTrajectory& ref_;
  arm::Arm& arm_;
  const arm::ImageSource* images_;  // null: no images recorded
  ScanObserver* observer_;          // null: nobody watching
  const double dt_;
  const PhantomFrame frame_;
  const JointCaps caps_;
  SafetyEventLog events_;
  const int record_every_;
  Recorder rec_;
  TrackingStatistics stats_;
  control::RobotData data_;
  MotionDrives drives_;
  PhaseMachine phases_;
  control::TaskGoal goal_;
  // Friction feed-forward, disturbance observer, configured tool (config.compensation).
  control::DisturbanceCompensation compensation_;
  Vector7d last_command_ = Vector7d::Zero();  // the torque sent the previous cycle
  // The null-space posture follows its target through a slow jerk-limited generator: where the
  // preflight's postures change branch, the arm reconfigures gently instead of whipping round.
  control::JerkLimitedFilter<7> posture_filter_;
  arm::UltrasoundFrame frame_buffer_;
  std::uint64_t last_frame_index_ = 0;
  double last_frame_t_ = -1.0;   // arm time of the last new frame (-1: none yet)
  std::uint64_t observed_frame_ = ~std::uint64_t(0);  // the last frame the observer was given
  double last_state_t_ = -1.0;
  bool joint_state_trusted_ = true;
  double peak_force_N_ = 0.0;
  double peak_move_force_N_ = 0.0;  // ... in the move to the start (free space)
  std::size_t cycle_ = 0;
  double last_t_ = 0.0;
};

ScanLoop::ScanLoop(const control::RobotModel& model, const ScanConfig& c, const ReferenceTrajectory& ref,
                   const PreflightResult& preflight, arm::Arm& arm, const ScanRunOptions& options,
                   std::vector<SafetyEvent>& events)
    : model_(model),
      config_(c),
      lim_(c.safety),
      ref_(ref),
      arm_(arm),
      images_(options.images),
      observer_(options.observer),
      dt_(arm.cycle_s()),
      frame_(c.base_from_phantom),
      caps_(joint_caps(model, c.safety)),
      events_(events),
      record_every_(record_every_cycles(c.record_rate_hz, dt_)),
      data_(model.make_data()),
      drives_(dt_, c),
      phases_(model, c, ref, preflight, frame_, drives_, events_, dt_, arm.joint_state().t),
      compensation_(c.compensation, effort_limits(model)),
      posture_filter_(dt_) {
  const double expected_s = ref.duration() + c.runner.reserve_margin_s;
  rec_.reserve(recording_capacity(expected_s, dt_, record_every_, expected_images(images_)));
  stats_.reserve(static_cast<std::size_t>(ref.duration() / dt_) + 1024);
  events.reserve(64);
  goal_.posture = preflight.start_q;
  posture_filter_.set_limits(Vector7d::Constant(lim_.posture_speed_rad_per_s),
                            Vector7d::Constant(c.runner.posture_accel_rad_per_s2),
                            Vector7d::Constant(c.runner.posture_jerk_rad_per_s3));
  posture_filter_.reset(arm.joint_state().q);
}

std::optional<ScanStop> ScanLoop::cycle(const std::function<void(const ScanProgress&)>& progress) {
  const arm::JointState js = arm_.joint_state();
  const arm::ForceTorque ft = arm_.wrench();
  const double t = js.t;
  last_t_ = t;
  // --- sensors, the run's budget ---------------------------------------------------------------
  if (auto stop = stop_on(check_sensors(js, ft, last_state_t_, caps_, lim_))) return stop;
  last_state_t_ = t;
  if (auto stop = check_image_stream(t)) return stop;
  if (auto stop = phases_.watchdog(t)) return stop;
  // --- kinematics, the force stop ---------------------------------------------------------------
  control::update(model_, data_, js.q, js.dq);
  const Vector3d f_s = data_.flange.linear() * (ft.force - phases_.ft_bias());  // on the tissue, base frame
  const Vector3d t_s = data_.flange.linear() * ft.torque;
  if (phases_.phase() != ScanPhase::kBias) {
    peak_force_N_ = std::max(peak_force_N_, f_s.norm());
    if (phases_.phase() == ScanPhase::kMoveToStart) peak_move_force_N_ = std::max(peak_move_force_N_, f_s.norm());
    if (auto stop = stop_on(check_sensed_force(f_s.norm(), t, lim_))) return stop;
  }
  // --- phase step, posture, contact specification ---------------------------------------------
  const PhaseSensing sensing{t, js, ft.force, data_, f_s};
  const PhaseCommand& command = phases_.step(sensing);
  step_posture();
  step_contact_specification(command.want_contact);
  // --- shaping of the motion and force commands, the law, shaping of the torque ------------------
  const bool motion_done = step_motion(command, t);
  step_force(command.force_N, t);
  const control::TaskState ts = control::task_state(data_, js.q, js.dq, f_s, arm_.gravity_compensated());
  const control::ControlOutput& out = drives_.controller.compute(ts, goal_, drives_.spec, dt_);
  const Vector7d applied = arm_.gravity_compensated() ? last_command_ : Vector7d(last_command_ - data_.g);
  const Vector3d m_s = t_s + (data_.flange.translation() - data_.position).cross(f_s);  // about the task point
  const control::DisturbanceCompensationOutput& comp = compensation_.update(data_, applied, f_s, m_s, drives_.spec.in_contact, dt_);
  const ShapedTorque tau = shape_torque(out.torque + comp.torque, js.dq, caps_, lim_, t);
  note(tau.events);
  // --- completion of the phase on this cycle's motion, its budget --------------------------------
  const MotionStatus motion{motion_done, (data_.position - command.target_p).norm(), ts.velocity.head<3>().norm(),
                            data_.position - command.target_p};
  if (auto stop = phases_.complete(sensing, motion)) return stop;
  // --- statistics, recording ----------------------------------------------------------------------
  TrackingErrors errors = TrackingErrors::none();
  if (phases_.phase() == ScanPhase::kFollow) {
    errors = tracking_errors(data_, drives_.spec, phases_.reference(), f_s, out.desired_force, phases_.normal_b(),
                             frame_, lim_.force_cap_N);
    stats_.add(errors);
  }
  step_recording(t, f_s, t_s, js, tau, out, errors);
  // --- command, advance -----------------------------------------------------------------------------
  try {
    arm_.command(tau.torque);
    last_command_ = tau.torque;
  } catch (const SafetyStop& e) {
    events_.note(SafetyEventKind::kCommandRefused, t, -1, 0, 0, true);
    return ScanStop{true, e.what()};
  }
  report_progress(progress, t, f_s);
  arm_.wait_cycle();
  ++cycle_;
  return std::nullopt;
}

std::optional<ScanStop> ScanLoop::stop_on(const SensorCheck& check) {
  if (check.ok) return std::nullopt;
  events_.note(check.event);
  if (!check.joint_state_trusted) joint_state_trusted_ = false;
  return ScanStop{true, check.message};
}

void ScanLoop::note(const ShapingEvents& events) {
  for (const SafetyEvent& e : events) events_.note(e);
}

void ScanLoop::step_posture() {
  if (phases_.posture_direct()) {
    goal_.posture = phases_.posture_target();
    posture_filter_.reset(phases_.posture_target());
  } else {
    posture_filter_.update(phases_.posture_target());
    goal_.posture = posture_filter_.position();
  }
}

void ScanLoop::step_contact_specification(bool want_contact) {
  if (want_contact) {
    drives_.spec = control::contact_specification(phases_.normal_b());
  } else if (drives_.spec.in_contact) {
    drives_.spec = control::free_space_specification();
    drives_.force_cmd.reset(control::JerkLimitedFilter<1>::Vector::Zero());
  }
}

// The target into the workspace box, then through the pose generator (or, for the joint-space
// move, as the goal itself); true when the generator is on its target.
bool ScanLoop::step_motion(const PhaseCommand& command, double t) {
  const ShapedTarget target = project_into_workspace(frame_.P * command.target_p, lim_, t);
  note(target.events);
  if (command.direct_goal) {
    goal_.position = frame_.B * target.position_ph;
    goal_.rotation = command.target_R;
    return drives_.joint_move.remaining_time() <= 0.0;
  }
  const bool done = drives_.motion.step(frame_.B * target.position_ph, command.target_R);
  goal_.position = drives_.motion.position();
  goal_.rotation = drives_.motion.rotation();
  return done;
}

void ScanLoop::step_force(double force_N, double t) {
  if (!drives_.spec.in_contact) {
    goal_.force_N = 0.0;
    return;
  }
  const ShapedForce force = shape_force_command(force_N, drives_.force_cmd, lim_, t);
  note(force.events);
  goal_.force_N = force.goal_N;
}

void ScanLoop::step_recording(double t, const Vector3d& f_s, const Vector3d& t_s, const arm::JointState& js,
                              const ShapedTorque& tau, const control::ControlOutput& out,
                              const TrackingErrors& errors) {
  if (cycle_ % record_every_ == 0) {
    rec_.add_cycle(t, data_, f_s, t_s, js, tau.torque, goal_, phases_.reference(), out.desired_force,
                   phases_.normal_b(), static_cast<double>(phases_.phase()), out.alpha, frame_, errors);
    if (observer_) observer_->on_sample(t, probe_in_base());
  }
  if (!images_ || !images_->latest(frame_buffer_)) return;
  if (frame_buffer_.index != last_frame_index_) {
    last_frame_index_ = frame_buffer_.index;
    last_frame_t_ = t;
  }
  rec_.add_image(frame_buffer_);
  // latest() gives the newest frame every cycle; the observer sees each frame once.
  if (observer_ && frame_buffer_.pixels && frame_buffer_.index != observed_frame_) {
    observed_frame_ = frame_buffer_.index;
    observer_->on_frame(frame_buffer_, probe_in_base());
  }
}

std::optional<ScanStop> ScanLoop::check_image_stream(double t) {
  // Only once a frame came: a source may take a while to connect, and a scan without any
  // frame is the operator's call (the summary says images: 0).
  if (last_frame_t_ < 0.0 || t - last_frame_t_ <= lim_.image_timeout_s) return std::nullopt;
  events_.note(SafetyEventKind::kImageLoss, t, -1, t - last_frame_t_, lim_.image_timeout_s, true);
  return ScanStop{true, "no ultrasound frame for " + std::to_string(t - last_frame_t_) + " s (image source lost)"};
}

Eigen::Isometry3d ScanLoop::probe_in_base() const {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = data_.rotation;
  T.translation() = data_.position;
  return T;
}

void ScanLoop::report_progress(const std::function<void(const ScanProgress&)>& progress, double t,
                               const Vector3d& f_s) {
  if (!progress || cycle_ % static_cast<std::size_t>(config_.runner.progress_every_cycles) != 0) return;
  const ReferenceSample& now_ref = phases_.reference();
  ScanProgress pr;
  pr.phase = phases_.phase();
  pr.t_s = t;
  pr.fraction = ref_.duration() > 0 ? std::min(1.0, phases_.follow_time() / ref_.duration()) : 1.0;
  pr.leg = now_ref.leg;
  pr.legs = ref_.legs;
  pr.force_N = f_s.dot(phases_.normal_b());
  pr.desired_force_N = goal_.force_N;
  pr.position_error_m = (data_.position - frame_.B * now_ref.position).norm();
  progress(pr);
}

bool ScanLoop::brake_if_trusted() {
  if (!joint_state_trusted_) return false;
  BrakeOptions bo;
  bo.min_cycles = config_.runner.brake_min_cycles;
  bo.torque_cap_Nm = caps_.torque.minCoeff();
  // The arm may fail again while braking (a transport that is gone); the recording must survive.
  try {
    return brake_to_rest(model_, data_, arm_, bo);
  } catch (const std::exception& e) {
    log::warn("braking after the stop failed: ", e.what());
  }
  return false;
}

double ScanLoop::retract_if_possible(SafetyEventKind kind, ScanPhase phase) {
  // A force stop is in contact whatever the phase: e.g. a descent in free space that ran into a
  // skin higher than the calibration said, which must not be left pressed at the stop threshold.
  const bool in_contact = kind == SafetyEventKind::kForceStop || phase == ScanPhase::kApproach ||
                          phase == ScanPhase::kForceRamp || phase == ScanPhase::kFollow ||
                          phase == ScanPhase::kRelease;
  const bool arm_usable = kind == SafetyEventKind::kForceStop || kind == SafetyEventKind::kStaleSensor ||
                          kind == SafetyEventKind::kNonFiniteSensor || kind == SafetyEventKind::kImageLoss;
  if (!joint_state_trusted_ || !in_contact || !arm_usable || !(config_.contact.retract_m > 0.0)) return 0.0;
  RetractOptions ro;
  ro.distance_m = config_.contact.retract_m;
  ro.torque_cap_Nm = caps_.torque.minCoeff();
  const double lifted = retract_after_stop(model_, data_, arm_, ro);
  if (lifted > 0.0) log::info("after the stop the probe was lifted ", 1e3 * lifted, " mm off the skin");
  else log::warn("after the stop the probe could not be lifted off the skin");
  return lifted;
}

void ScanLoop::finish(ScanResult& res) {
  res.cycles = cycle_;
  res.duration_s = rec_.t.empty() ? 0.0 : rec_.t.back() - rec_.t.front();
  res.follow_duration_s = phases_.follow_time();
  res.images = rec_.image_t.size();
  res.peak_force_N = peak_force_N_;
  res.peak_move_force_N = peak_move_force_N_;
  std::copy(phases_.phase_start_s(), phases_.phase_start_s() + 8, res.phase_start_s);
  stats_.finish(res.position_error_m, res.orientation_error_deg, res.force_error_N, res.force_error_nominal_N);
}

}  // namespace

ScanRunner::ScanRunner(const control::RobotModel& model, const ScanConfig& config, const ReferenceTrajectory& reference,
                       const PreflightResult& preflight)
    : model_(model), config_(config), ref_(reference), preflight_(preflight) {}

ScanResult ScanRunner::run(arm::Arm& arm, const std::function<void(const ScanProgress&)>& progress) {
  return run(arm, nullptr, progress);
}

ScanResult ScanRunner::run(arm::Arm& arm, const arm::ImageSource* images,
                           const std::function<void(const ScanProgress&)>& progress) {
  ScanRunOptions options;
  options.images = images;
  options.progress = progress;
  return run(arm, options);
}

namespace {

// What an exception out of the arm ends the run with, noted as the stopping event at t (the
// arm clock of the last joint state read).
ScanStop stop_on_exception(const std::exception_ptr& error, double t, std::vector<SafetyEvent>& events) {
  try {
    std::rethrow_exception(error);
  } catch (const SafetyStop& e) {  // the arm refuses to go on
    events.push_back({t, SafetyEventKind::kArmStop, -1, 0.0, 0.0, true, 1});
    return ScanStop{true, e.what()};
  } catch (const RuntimeFailure& e) {
    return ScanStop{false, e.what()};
  } catch (const std::exception& e) {
    // Anything else a transport throws (a lost connection, a protocol error): a safety stop, so
    // that the arm is braked where it can be and the session up to here is written.
    events.push_back({t, SafetyEventKind::kArmFailure, -1, 0.0, 0.0, true, 1});
    return ScanStop{true, std::string("the arm failed: ") + e.what()};
  }
}

}  // namespace

ScanResult ScanRunner::run(arm::Arm& arm, const ScanRunOptions& options) {
  const std::function<void(const ScanProgress&)>& progress = options.progress;
  const auto wall0 = std::chrono::steady_clock::now();
  ScanResult res;
  std::optional<ScanStop> stop;
  try {
    arm.start();
  } catch (const std::exception& e) {
    res.events.push_back({0.0, SafetyEventKind::kArmFailure, -1, 0.0, 0.0, true, 1});
    stop = ScanStop{true, std::string("the arm could not be started: ") + e.what()};
  }
  // An arm that was not taken over gets no command at all, not even the brake's: its driver
  // still holds it. The loop reads the arm as it is set up, so a transport that failed right
  // after the start ends the run here, with its event, instead of throwing out of run().
  std::optional<ScanLoop> loop;
  if (!stop) {
    try {
      loop.emplace(model_, config_, ref_, preflight_, arm, options, res.events);
    } catch (...) {
      stop = stop_on_exception(std::current_exception(), 0.0, res.events);
    }
  }
  if (loop) {
    try {
      while (!stop && loop->phase() != ScanPhase::kDone) stop = loop->cycle(progress);
    } catch (...) {
      stop = stop_on_exception(std::current_exception(), loop->last_time_s(), res.events);
    }
  }
  res.completed = !stop;
  if (stop) {
    res.safety_stop = stop->safety;
    res.stop_reason = stop->reason;
    if (loop) {
      const ScanPhase stop_phase = loop->phase();
      if (loop->brake_if_trusted() && stop->safety && !res.events.empty())
        res.retracted_m = loop->retract_if_possible(res.events.back().kind, stop_phase);
    }
  }
  // Released at once, before the session is built: a driver whose watchdog expects a command
  // every few ms holds the arm on its own from here on.
  arm.stop();
  if (loop) {
    loop->finish(res);
  } else {
    for (double& t : res.phase_start_s) t = -1.0;  // no phase ever started
  }
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const Recorder nothing_recorded;
  const Recorder& recorded = loop ? loop->recorder() : nothing_recorded;  // (both lvalues: no copy)
  res.session = build_session(recorded, config_, ref_, res.events, res);
  return res;
}

nlohmann::json phase_start_json(const ScanResult& result) {
  nlohmann::json phases = nlohmann::json::object();
  for (int p = 0; p < 8; ++p) phases[to_string(static_cast<ScanPhase>(p))] = result.phase_start_s[p];
  return phases;
}

nlohmann::json scan_summary_json(const ScanResult& r, const ReferenceTrajectory& ref, const ScanConfig& c) {
  nlohmann::json events = nlohmann::json::array();
  for (const auto& e : r.events) events.push_back(safety_event_json(e));
  return {{"format", "robus-scan-summary"},
          {"source", ref.source},
          {"input", ref.input},
          {"frame", "phantom"},
          {"completed", r.completed},
          {"safety_stop", r.safety_stop},
          {"stop_reason", r.stop_reason},
          {"position_error_mean_m", io::json_vector(r.position_error_m.mean)},
          {"position_error_p95_m", io::json_vector(r.position_error_m.p95)},
          {"orientation_error_mean_deg", io::json_vector(r.orientation_error_deg.mean)},
          {"orientation_error_p95_deg", io::json_vector(r.orientation_error_deg.p95)},
          {"force_error_mean_N", io::json_vector(r.force_error_N.mean)},
          {"force_error_p95_N", io::json_vector(r.force_error_N.p95)},
          {"force_error_nominal_mean_N", io::json_vector(r.force_error_nominal_N.mean)},
          {"force_error_nominal_p95_N", io::json_vector(r.force_error_nominal_N.p95)},
          {"motion_samples", r.position_error_m.samples},
          {"force_samples", r.force_error_N.samples},
          {"peak_force_N", r.peak_force_N},
          {"peak_move_force_N", r.peak_move_force_N},
          {"retracted_after_stop_m", r.retracted_m},
          {"force_cap_N", c.safety.force_cap_N},
          {"duration_s", r.duration_s},
          {"follow_duration_s", r.follow_duration_s},
          {"reference_duration_s", ref.duration()},
          {"cycles", r.cycles},
          {"images", r.images},
          {"wall_s", r.wall_s},
          {"real_time_factor", r.wall_s > 0 ? r.duration_s / r.wall_s : 0.0},
          {"phase_start_s", phase_start_json(r)},
          {"force_modulation", {{"beta_per_m", c.modulation.beta}, {"min_force_N", c.modulation.min_force_N}}},
          {"safety_events", events},
          {"provenance", provenance().to_json()}};
}

}  // namespace robus::scan
