#include "scan/scan_runner.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "control/trajectory_generator.h"
#include "control/unified_controller.h"
#include "core/errors.h"
#include "core/provenance.h"
#include "scan/brake.h"

namespace robus::scan {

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
  }
  return "?";
}

nlohmann::json safety_event_json(const SafetyEvent& e) {
  nlohmann::json j = {{"t_s", e.t_s}, {"kind", to_string(e.kind)}, {"stop", e.stop}, {"value", e.value},
                      {"limit", e.limit}, {"count", e.count}};
  if (e.index >= 0) j["index"] = e.index;
  return j;
}

namespace {

using control::Vector6d;
using control::Vector7d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

Matrix3d exp_so3(const Vector3d& r) {
  const double a = r.norm();
  if (a < 1e-12) return Matrix3d::Identity();
  return Eigen::AngleAxisd(a, r / a).toRotationMatrix();
}
Vector3d log_so3(const Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

// Jerk-limited generator of the commanded task pose: position in the base frame, orientation
// as a rotation vector about an anchor that is moved along whenever it grows past 0.05 rad,
// so that the rotation-vector rates stay the angular rates.
class PoseGenerator {
 public:
  explicit PoseGenerator(double dt) : trans_(dt), rot_(dt) {}
  void set_limits(double v, double a, double j, double w, double wa, double wj) {
    trans_.setLimits(Vector3d::Constant(v), Vector3d::Constant(a), Vector3d::Constant(j));
    rot_.setLimits(Vector3d::Constant(w), Vector3d::Constant(wa), Vector3d::Constant(wj));
  }
  void seed(const Vector3d& p, const Matrix3d& R, const Vector3d& v, const Vector3d& w) {
    anchor_ = R;
    trans_.reset(p, v);
    rot_.reset(Vector3d::Zero(), anchor_.transpose() * w);
  }
  // One cycle toward the target; returns true when both are on target.
  bool step(const Vector3d& target_p, const Matrix3d& target_R) {
    const auto rt = trans_.update(target_p);
    const auto rr = rot_.update(log_so3(anchor_.transpose() * target_R));
    const Vector3d r = rot_.position();
    if (r.norm() > 0.05) {
      const Matrix3d E = exp_so3(r);
      anchor_ = anchor_ * E;
      rot_.reset(Vector3d::Zero(), E.transpose() * rot_.velocity(), E.transpose() * rot_.acceleration());
    }
    return rt == control::OtgResult::kFinished && rr == control::OtgResult::kFinished;
  }
  Vector3d position() const { return trans_.position(); }
  Matrix3d rotation() const { return anchor_ * exp_so3(rot_.position()); }

 private:
  control::JerkLimitedFilter<3> trans_, rot_;
  Matrix3d anchor_ = Matrix3d::Identity();
};

// Columns of the recording, reserved before the loop.
struct Recorder {
  std::vector<double> t, pos, quat, force, torque, q, dq, tau, cmd_tau, des_pos, des_quat, ref_pos, des_force, normal,
      phase, alpha;
  std::vector<double> image_t;
  std::vector<std::uint8_t> pixels;
  int width = 0, height = 0;
  double spacing_x = 0, spacing_y = 0;
  Eigen::Matrix4d image_to_probe = Eigen::Matrix4d::Identity();
  void reserve(std::size_t n, std::size_t frames, std::size_t frame_bytes) {
    for (auto* v : {&t, &phase, &alpha}) v->reserve(n);
    for (auto* v : {&pos, &force, &torque, &des_pos, &ref_pos, &des_force, &normal}) v->reserve(3 * n);
    for (auto* v : {&quat, &des_quat}) v->reserve(4 * n);
    for (auto* v : {&q, &dq, &tau, &cmd_tau}) v->reserve(7 * n);
    image_t.reserve(frames);
    pixels.reserve(frames * frame_bytes);
  }
};

void put3(std::vector<double>& v, const Vector3d& x) { v.insert(v.end(), x.data(), x.data() + 3); }
void put7(std::vector<double>& v, const Vector7d& x) { v.insert(v.end(), x.data(), x.data() + 7); }
void putq(std::vector<double>& v, const Matrix3d& R) {
  const Eigen::Quaterniond q(R);
  v.push_back(q.w());
  v.push_back(q.x());
  v.push_back(q.y());
  v.push_back(q.z());
}

Eigen::MatrixXd as_matrix(const std::vector<double>& v, int cols) {
  const Eigen::Index rows = static_cast<Eigen::Index>(v.size() / cols);
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(v.data(), rows, cols);
}

void finish_statistics(std::vector<float>* abs_values, AxisStatistics& s) {
  for (int i = 0; i < 3; ++i) {
    auto& v = abs_values[i];
    s.samples = v.size();
    if (v.empty()) continue;
    double sum = 0.0;
    for (float x : v) sum += x;
    s.mean[i] = sum / static_cast<double>(v.size());
    const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(std::ceil(0.95 * v.size())) - 1);
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    s.p95[i] = v[k];
  }
}

io::Session build_session(const Recorder& r, const ScanConfig& config, const ReferenceTrajectory& ref,
                          const std::vector<SafetyEvent>& events, const ScanResult& result) {
  io::Session s;
  const std::size_t n = r.t.size();
  io::PoseStream pose;
  io::WrenchStream wrench;
  pose.t = wrench.t = r.t;
  pose.body = "probe";
  pose.frame = wrench.frame = "phantom";
  pose.position.resize(n);
  pose.orientation.resize(n);
  pose.status.assign(n, 1);
  wrench.force.resize(n);
  wrench.torque.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    pose.position[i] = Vector3d(r.pos.data() + 3 * i);
    pose.orientation[i] = Eigen::Quaterniond(r.quat[4 * i], r.quat[4 * i + 1], r.quat[4 * i + 2], r.quat[4 * i + 3]);
    wrench.force[i] = Vector3d(r.force.data() + 3 * i);
    wrench.torque[i] = Vector3d(r.torque.data() + 3 * i);
  }
  s.probe_pose = std::move(pose);
  s.wrench = std::move(wrench);
  io::JointStream joints;
  joints.t = r.t;
  joints.q = as_matrix(r.q, 7);
  joints.dq = as_matrix(r.dq, 7);
  joints.tau = as_matrix(r.tau, 7);
  s.joint_state = std::move(joints);
  io::CommandStream cmd;
  cmd.t = r.t;
  cmd.channels["torque"] = as_matrix(r.cmd_tau, 7);
  cmd.units["torque"] = "N m, joint torque command excluding gravity";
  cmd.channels["desired_position"] = as_matrix(r.des_pos, 3);
  cmd.units["desired_position"] = "m, phantom frame, after the motion generator";
  cmd.channels["desired_orientation"] = as_matrix(r.des_quat, 4);
  cmd.units["desired_orientation"] = "quaternion w x y z, phantom frame";
  cmd.channels["reference_position"] = as_matrix(r.ref_pos, 3);
  cmd.units["reference_position"] = "m, phantom frame, the path or expert pose";
  cmd.channels["desired_force"] = as_matrix(r.des_force, 3);
  cmd.units["desired_force"] = "N, phantom frame, F_d after interpolation, cap and modulation (0 in free space)";
  cmd.channels["contact_normal"] = as_matrix(r.normal, 3);
  cmd.units["contact_normal"] = "unit, phantom frame, direction of the force on the tissue";
  cmd.channels["phase"] = as_matrix(r.phase, 1);
  cmd.units["phase"] = "0 bias 1 move 2 approach 3 force-ramp 4 follow 5 release 6 retract 7 done";
  cmd.channels["alpha"] = as_matrix(r.alpha, 1);
  cmd.units["alpha"] = "force modulation blend";
  s.commands = std::move(cmd);
  if (!r.image_t.empty()) {
    io::UltrasoundStream us;
    us.t = r.image_t;
    us.width = r.width;
    us.height = r.height;
    us.pixels = r.pixels;
    us.spacing_x_m = r.spacing_x;
    us.spacing_y_m = r.spacing_y;
    us.image_to_probe = r.image_to_probe;
    s.ultrasound = std::move(us);
  }
  nlohmann::json ev = nlohmann::json::array();
  for (const auto& e : events) ev.push_back(safety_event_json(e));
  s.metadata["safety_events"] = ev;
  s.metadata["configuration"] = scan_config_json(config);
  const Eigen::Quaterniond qb(config.base_from_phantom.linear());
  s.metadata["calibration"] = {
      {"phantom_in_base",
       {{"translation_m",
         {config.base_from_phantom.translation().x(), config.base_from_phantom.translation().y(),
          config.base_from_phantom.translation().z()}},
        {"rotation_wxyz", {qb.w(), qb.x(), qb.y(), qb.z()}}}}};
  nlohmann::json phases = nlohmann::json::object();
  for (int p = 0; p < 8; ++p) phases[to_string(static_cast<ScanPhase>(p))] = result.phase_start_s[p];
  s.metadata["scan"] = {{"source", ref.source},       {"input", ref.input},
                        {"completed", result.completed}, {"safety_stop", result.safety_stop},
                        {"stop_reason", result.stop_reason}, {"phase_start_s", phases}};
  return s;
}

}  // namespace

ScanRunner::ScanRunner(const control::RobotModel& model, const ScanConfig& config, const ReferenceTrajectory& reference,
                       const PreflightResult& preflight)
    : model_(model), config_(config), ref_(reference), preflight_(preflight) {}

ScanResult ScanRunner::run(arm::Arm& arm, const std::function<void(const ScanProgress&)>& progress) {
  const auto wall0 = std::chrono::steady_clock::now();
  const ScanConfig& c = config_;
  const SafetyLimits& lim = c.safety;
  const ContactOptions& co = c.contact;
  const double dt = arm.cycle_s();
  const Eigen::Isometry3d& B = c.base_from_phantom;
  const Matrix3d R_bp = B.linear(), R_pb = R_bp.transpose();
  const Eigen::Isometry3d P = B.inverse();

  ScanResult res;
  Recorder rec;
  const double expected_s = ref_.duration() + 60.0;
  const double time_budget_s = arm.joint_state().t + ref_.duration() + 180.0;
  const int record_every = std::max(1, static_cast<int>(std::lround(1.0 / (c.record_rate_hz * dt))));
  const std::size_t expected_rows = static_cast<std::size_t>(expected_s / (dt * record_every)) + 16;
  const arm::UltrasoundStreamInfo images = arm.ultrasound_stream();
  const std::size_t expected_frames = static_cast<std::size_t>(expected_s * std::max(1.0, images.rate_hz)) + 16;
  rec.reserve(expected_rows, images.present ? expected_frames : 0,
              images.present ? static_cast<std::size_t>(images.width) * images.height : 0);
  std::vector<float> err_pos[3], err_ori[3], err_force[3], err_nominal[3];
  const std::size_t expected_follow = static_cast<std::size_t>(ref_.duration() / dt) + 1024;
  for (int i = 0; i < 3; ++i)
    for (auto* v : {&err_pos[i], &err_ori[i], &err_force[i], &err_nominal[i]}) v->reserve(expected_follow);
  res.events.reserve(64);

  control::RobotData data = model_.makeData();
  control::RobotData move_data = model_.makeData();  // forward kinematics of the joint-space move
  control::JerkLimitedFilter<7> joint_move(dt);
  joint_move.setLimits(Vector7d::Constant(lim.max_joint_speed_rad_per_s), Vector7d::Constant(lim.max_joint_accel_rad_per_s2),
                       Vector7d::Constant(lim.max_joint_jerk_rad_per_s3));
  control::UnifiedController controller(c.gains, c.modulation);
  PoseGenerator motion(dt);
  control::JerkLimitedFilter<1> force_cmd(dt);
  force_cmd.setLimits(control::JerkLimitedFilter<1>::Vector::Constant(lim.force_rate_N_per_s),
                      control::JerkLimitedFilter<1>::Vector::Constant(lim.force_accel_N_per_s2),
                      control::JerkLimitedFilter<1>::Vector::Constant(lim.force_jerk_N_per_s3));
  auto normal_limits = [&] {
    motion.set_limits(lim.max_speed_m_per_s, lim.max_accel_m_per_s2, lim.max_jerk_m_per_s3,
                      lim.max_angular_speed_rad_per_s, lim.max_angular_accel_rad_per_s2, lim.max_angular_jerk_rad_per_s3);
  };
  normal_limits();

  Vector7d torque_cap, velocity_cap, lower, upper;
  for (int i = 0; i < 7; ++i) {
    const auto& l = model_.jointLimits()[i];
    torque_cap[i] = l.effort > 0 ? lim.torque_fraction * l.effort : 1e9;
    velocity_cap[i] = l.velocity > 0 ? lim.joint_velocity_fraction * l.velocity : 1e9;
    lower[i] = l.continuous ? -1e9 : l.lower + lim.joint_position_margin_rad;
    upper[i] = l.continuous ? 1e9 : l.upper - lim.joint_position_margin_rad;
  }

  // Non-stopping events are merged per kind (count), stopping ones end the run.
  auto note = [&](SafetyEventKind kind, double t, int index, double value, double limit, bool stop) {
    if (!stop)
      for (auto& e : res.events)
        if (e.kind == kind && !e.stop) {
          ++e.count;
          return;
        }
    res.events.push_back({t, kind, index, value, limit, stop, 1});
  };

  const ReferenceSample& first = ref_.samples.front();
  const Vector3d up_first_ph = first.orientation * Vector3d::UnitZ();
  const bool start_in_contact = first.contact;

  ScanPhase phase = ScanPhase::kBias;
  // Every phase but the follow (bounded by the reference) has a time budget: an arm that cannot
  // settle on a target (a model error, an obstacle) ends the scan instead of waiting forever.
  double phase_deadline = 0.0;
  auto budget_s = [&](ScanPhase p) {
    switch (p) {
      case ScanPhase::kBias: return 10.0;
      case ScanPhase::kMoveToStart: return 120.0;
      case ScanPhase::kApproach: return co.max_approach_m / co.approach_speed_m_per_s + 10.0;
      case ScanPhase::kRelease: return 15.0;
      case ScanPhase::kRetract: return 30.0;
      default: return 1e300;
    }
  };
  auto enter = [&](ScanPhase p, double t) {
    phase = p;
    res.phase_start_s[static_cast<int>(p)] = t;
    phase_deadline = t + budget_s(p);
  };
  enter(ScanPhase::kBias, arm.joint_state().t);
  for (int p = 1; p < 8; ++p) res.phase_start_s[p] = -1.0;

  Vector3d bias_sum = Vector3d::Zero(), ft_bias = Vector3d::Zero();
  int bias_n = 0;
  double tau_follow = 0.0, last_state_t = -1.0, phase_clock = 0.0;
  std::size_t ref_cursor = 0, posture_cursor = 0, cycle = 0;
  control::TaskSpecification spec = control::free_space_specification();
  control::TaskGoal goal;
  goal.posture = preflight_.start_q;
  // The null-space posture follows its target through a slow jerk-limited generator: where the
  // preflight's postures change branch, the arm reconfigures gently instead of whipping round.
  Vector7d posture_target = preflight_.start_q;
  control::JerkLimitedFilter<7> posture_filter(dt);
  posture_filter.setLimits(Vector7d::Constant(lim.posture_speed_rad_per_s), Vector7d::Constant(1.0),
                           Vector7d::Constant(5.0));
  posture_filter.reset(arm.joint_state().q);
  Vector3d hold_p = Vector3d::Zero(), target_p = Vector3d::Zero(), n_b = -(R_bp * up_first_ph);
  Matrix3d hold_R = Matrix3d::Identity(), target_R = Matrix3d::Identity();
  ReferenceSample now_ref = first;
  std::uint64_t last_frame = ~std::uint64_t(0);
  arm::UltrasoundFrame frame;
  bool seeded = false, arm_ok = true;
  int move_stage = 0;                       // lift, joint-space move at the clearance height, descend
  double settle_clock = 0.0;                // time at rest near the stand-off
  Vector3d move_lift_ph = Vector3d::Zero();  // lift target (phantom frame)
  Matrix3d move_R = Matrix3d::Identity();

  auto reseed = [&](const control::RobotData& d, const Vector7d& dq) {
    const Vector6d v = d.J * dq;
    motion.seed(d.position, d.rotation, v.head<3>(), v.tail<3>());
  };

  try {
    while (phase != ScanPhase::kDone) {
      const arm::JointState js = arm.joint_state();
      const arm::ForceTorque ft = arm.wrench();
      const double t = js.t;
      // --- sensor checks --------------------------------------------------------------------
      if (!js.q.allFinite() || !js.dq.allFinite()) {
        note(SafetyEventKind::kNonFiniteSensor, t, -1, 0, 0, true);
        arm_ok = false;
        throw SafetyStop("non-finite joint state");
      }
      if (!ft.valid || !ft.force.allFinite() || !ft.torque.allFinite()) {
        note(SafetyEventKind::kNonFiniteSensor, t, -1, 0, 0, true);
        throw SafetyStop("the F/T sensor reports non-finite or invalid data");
      }
      if (t - ft.t > lim.stale_sensor_s) {
        note(SafetyEventKind::kStaleSensor, t, -1, t - ft.t, lim.stale_sensor_s, true);
        throw SafetyStop("the F/T reading is " + std::to_string(1e3 * (t - ft.t)) + " ms old");
      }
      if (last_state_t >= 0.0 && !(t > last_state_t)) {
        note(SafetyEventKind::kStaleSensor, t, -1, 0.0, lim.stale_sensor_s, true);
        arm_ok = false;
        throw SafetyStop("the joint state did not advance");
      }
      last_state_t = t;
      for (int i = 0; i < 7; ++i) {
        if (js.q[i] < lower[i] || js.q[i] > upper[i]) {
          note(SafetyEventKind::kJointPositionStop, t, i, js.q[i], js.q[i] < lower[i] ? lower[i] : upper[i], true);
          throw SafetyStop("joint " + std::to_string(i + 1) + " came within the margin of its limit");
        }
        if (std::abs(js.dq[i]) > velocity_cap[i]) {
          note(SafetyEventKind::kJointVelocityStop, t, i, js.dq[i], velocity_cap[i], true);
          throw SafetyStop("joint " + std::to_string(i + 1) + " exceeded its velocity limit");
        }
      }
      // Watchdog: a phase that never completes (a target the arm cannot settle on) must not run,
      // and record, forever.
      if (t > time_budget_s)
        throw RuntimeFailure(std::string("the scan did not finish within ") + std::to_string(time_budget_s) +
                             " s (stuck in phase " + to_string(phase) +
                             (phase == ScanPhase::kMoveToStart ? ", stage " + std::to_string(move_stage) : std::string()) + ")");
      control::update(model_, data, js.q, js.dq);
      const Vector3d f_s = data.flange.linear() * (ft.force - ft_bias);  // on the tissue, base frame
      const Vector3d t_s = data.flange.linear() * ft.torque;
      if (phase != ScanPhase::kBias) {
        res.peak_force_N = std::max(res.peak_force_N, f_s.norm());
        if (f_s.norm() > lim.force_stop_N) {
          note(SafetyEventKind::kForceStop, t, -1, f_s.norm(), lim.force_stop_N, true);
          throw SafetyStop("sensed force above the stop threshold");
        }
      }
      if (!seeded) {
        hold_p = data.position;
        hold_R = data.rotation;
        reseed(data, js.dq);
        seeded = true;
      }
      double force_target = 0.0;
      bool want_contact = spec.in_contact;
      bool direct_goal = false;
      const ScanPhase phase_at_start = phase;
      // --- phase logic --------------------------------------------------------------------------
      switch (phase) {
        case ScanPhase::kBias:
          target_p = hold_p;
          target_R = hold_R;
          posture_target = js.q;
          bias_sum += ft.force;
          if (++bias_n >= co.ft_bias_samples) {
            ft_bias = bias_sum / bias_n;
            enter(ScanPhase::kMoveToStart, t);
            move_stage = 0;
            move_lift_ph = P * data.position;
            move_lift_ph.y() = std::max(move_lift_ph.y(), preflight_.clearance_y_m);
            move_R = data.rotation;
          }
          break;
        case ScanPhase::kMoveToStart: {
          // Three stages, so that the probe does not sweep through the body: lift straight up
          // to the clearance height; a jerk-limited joint-space move to the configuration the
          // preflight found above the stand-off at that height, commanded directly in task space
          // (a straight joint path stays inside the limits and on the branch that reaches the
          // path, where a Cartesian one may wind a joint into its limit); descend to the
          // stand-off through the pose generator.
          const Vector3d standoff_ph = first.position + (start_in_contact ? co.standoff_m : 0.0) * up_first_ph;
          if (move_stage == 0) {
            target_p = B * move_lift_ph;
            target_R = move_R;
            posture_target = js.q;
          } else if (move_stage == 1) {
            joint_move.update(preflight_.clearance_q);
            control::update(model_, move_data, joint_move.position(), Vector7d::Zero());
            target_p = move_data.position;
            target_R = move_data.rotation;
            posture_target = joint_move.position();
            direct_goal = true;
          } else {
            target_p = B * standoff_ph;
            target_R = R_bp * first.orientation.toRotationMatrix();
            posture_target = preflight_.start_q;
          }
          break;
        }
        case ScanPhase::kApproach:
          target_p = B * Vector3d(first.position - co.max_approach_m * up_first_ph);
          target_R = R_bp * first.orientation.toRotationMatrix();
          if (f_s.dot(n_b) >= co.contact_threshold_N) {
            want_contact = true;
            enter(ScanPhase::kForceRamp, t);
            normal_limits();
            reseed(data, js.dq);
            force_cmd.reset(control::JerkLimitedFilter<1>::Vector::Constant(f_s.dot(n_b)));
            controller.reset_integrator();
            phase_clock = 0.0;
          }
          break;
        case ScanPhase::kForceRamp:
        case ScanPhase::kFollow: {
          if (phase == ScanPhase::kFollow) tau_follow += dt;
          now_ref = ref_.sample(phase == ScanPhase::kFollow ? tau_follow : 0.0, ref_cursor);
          target_p = B * now_ref.position;
          target_R = R_bp * now_ref.orientation.toRotationMatrix();
          n_b = R_bp * now_ref.normal;
          posture_target = posture_at(preflight_.postures, tau_follow, posture_cursor);
          if (now_ref.contact) {
            if (!spec.in_contact && f_s.dot(n_b) >= co.contact_threshold_N) {
              want_contact = true;  // touched down again (replay)
              force_cmd.reset(control::JerkLimitedFilter<1>::Vector::Constant(f_s.dot(n_b)));
              controller.reset_integrator();
            }
            force_target = now_ref.force_N;
          } else if (spec.in_contact) {
            want_contact = false;  // the expert lifted off
            reseed(data, js.dq);
          }
          if (phase == ScanPhase::kForceRamp) {
            phase_clock += dt;
            const bool settled = force_cmd.remainingTime() <= 0.0 &&
                                 std::abs(f_s.dot(n_b) - force_cmd.position()[0]) < co.settle_force_tolerance_N;
            if (settled || phase_clock > 3.0 + now_ref.force_N / lim.force_rate_N_per_s) enter(ScanPhase::kFollow, t);
          } else if (tau_follow >= ref_.duration()) {
            enter(ScanPhase::kRelease, t);
          }
          break;
        }
        case ScanPhase::kRelease:
          force_target = co.contact_threshold_N;
          if (!spec.in_contact || force_cmd.position()[0] <= co.contact_threshold_N + 1e-6) {
            want_contact = false;
            enter(ScanPhase::kRetract, t);
            reseed(data, js.dq);
            hold_p = data.position - co.retract_m * n_b;
            hold_R = data.rotation;
          }
          break;
        case ScanPhase::kRetract:
          target_p = hold_p;
          target_R = hold_R;
          break;
        case ScanPhase::kDone:
          break;
      }
      // --- posture of the null-space task ---------------------------------------------------------
      if (phase == ScanPhase::kBias || (phase == ScanPhase::kMoveToStart && move_stage == 1)) {
        goal.posture = posture_target;
        posture_filter.reset(posture_target);
      } else {
        posture_filter.update(posture_target);
        goal.posture = posture_filter.position();
      }
      // --- contact specification ---------------------------------------------------------------
      if (want_contact) {
        spec = control::contact_specification(n_b);
      } else if (spec.in_contact) {
        spec = control::free_space_specification();
        force_cmd.reset(control::JerkLimitedFilter<1>::Vector::Zero());
      }
      // --- motion command: workspace projection, jerk-limited generator -----------------------------
      Vector3d target_ph = P * target_p;
      const Vector3d clamped = target_ph.cwiseMax(lim.workspace_min_m).cwiseMin(lim.workspace_max_m);
      if ((clamped - target_ph).norm() > 1e-9) {
        note(SafetyEventKind::kWorkspaceProjection, t, -1, (clamped - target_ph).norm(), 0.0, false);
        target_ph = clamped;
      }
      bool motion_done = false;
      if (direct_goal) {
        goal.position = B * target_ph;
        goal.rotation = target_R;
        motion_done = joint_move.remainingTime() <= 0.0;
      } else {
        motion_done = motion.step(B * target_ph, target_R);
        goal.position = motion.position();
        goal.rotation = motion.rotation();
      }
      // --- force command: cap, interpolation ----------------------------------------------------------
      if (spec.in_contact) {
        if (force_target > lim.force_cap_N) {
          note(SafetyEventKind::kForceCommandSaturated, t, -1, force_target, lim.force_cap_N, false);
          force_target = lim.force_cap_N;
        }
        force_cmd.update(force_target);
        goal.force_N = std::min(force_cmd.position()[0], lim.force_cap_N);
      } else {
        goal.force_N = 0.0;
      }
      // --- the law ---------------------------------------------------------------------------------
      const control::TaskState ts = control::task_state(data, js.q, js.dq, f_s, arm.gravity_compensated());
      const control::ControlOutput& out = controller.compute(ts, goal, spec, dt);
      Vector7d tau = out.torque;
      // Soft joint-velocity limit before the hard stop: above a fraction of the limit a joint
      // gets viscous braking on the excess (the law's null space can otherwise spin a light
      // joint pair, shoulder and upper arm, at little cost to the task).
      for (int i = 0; i < 7; ++i) {
        const double soft = lim.soft_velocity_fraction * velocity_cap[i] / lim.joint_velocity_fraction;
        const double excess = std::abs(js.dq[i]) - soft;
        if (excess > 0.0) tau[i] -= std::copysign(lim.soft_velocity_damping_Nms * excess, js.dq[i]);
      }
      for (int i = 0; i < 7; ++i)
        if (std::abs(tau[i]) > torque_cap[i]) {
          note(SafetyEventKind::kTorqueSaturated, t, i, tau[i], torque_cap[i], false);
          tau[i] = std::clamp(tau[i], -torque_cap[i], torque_cap[i]);
        }
      // --- phase completion that depends on motion ------------------------------------------------------
      const double settle_err = (data.position - target_p).norm();
      const double speed = ts.velocity.head<3>().norm();
      // (Only for a phase that already ran its logic this cycle.)
      if (phase != phase_at_start) {
      } else if (phase == ScanPhase::kMoveToStart && move_stage == 0 && motion_done && settle_err < 2e-3) {
        move_stage = 1;
        joint_move.reset(js.q);
      } else if (phase == ScanPhase::kMoveToStart && move_stage == 1 && motion_done) {
        move_stage = 2;
        reseed(data, js.dq);
      } else if (phase == ScanPhase::kMoveToStart && move_stage == 2 && motion_done && speed < 5e-3 &&
                 (settle_err < 3e-3 || (settle_err < 5e-3 && (settle_clock += dt) > 2.0))) {
        // (At rest 3-5 mm off the stand-off for 2 s: the motion law's steady-state error at this
        // posture, e.g. from the payload error; the approach starts from wherever the probe is.)
        posture_target = preflight_.start_q;
        if (start_in_contact) {
          enter(ScanPhase::kApproach, t);
          motion.set_limits(co.approach_speed_m_per_s, lim.max_accel_m_per_s2, lim.max_jerk_m_per_s3,
                            lim.max_angular_speed_rad_per_s, lim.max_angular_accel_rad_per_s2,
                            lim.max_angular_jerk_rad_per_s3);
        } else {
          enter(ScanPhase::kFollow, t);
        }
      } else if (phase == ScanPhase::kApproach && motion_done) {
        note(SafetyEventKind::kNoContact, t, -1, co.max_approach_m, co.contact_threshold_N, true);
        throw RuntimeFailure("no contact within " + std::to_string(1e3 * co.max_approach_m) +
                             " mm below the first pose");
      } else if (phase == ScanPhase::kRetract && motion_done && speed < 5e-3) {
        enter(ScanPhase::kDone, t);
      } else if (t > phase_deadline) {
        note(SafetyEventKind::kPhaseTimeout, t, static_cast<int>(phase), settle_err, budget_s(phase), true);
        throw RuntimeFailure(std::string("the ") + to_string(phase) + " phase did not complete in " +
                             std::to_string(static_cast<int>(budget_s(phase))) + " s (stage " +
                             std::to_string(move_stage) + ", " + std::to_string(1e3 * settle_err) +
                             " mm from its target, moving at " + std::to_string(1e3 * speed) + " mm/s)");
      }
      // --- tracking errors of the follow phase (phantom frame) -------------------------------------------
      if (phase == ScanPhase::kFollow) {
        const Vector3d e_p = R_pb * (spec.omega_m.topLeftCorner<3, 3>() * (data.position - B * now_ref.position));
        const Vector3d e_r =
            R_pb * control::rotation_error(data.rotation, R_bp * now_ref.orientation.toRotationMatrix());
        for (int i = 0; i < 3; ++i) {
          err_pos[i].push_back(static_cast<float>(std::abs(e_p[i])));
          err_ori[i].push_back(static_cast<float>(std::abs(e_r[i]) * 180.0 / M_PI));
        }
        if (spec.in_contact && now_ref.contact) {
          const Matrix3d of = spec.omega_f.topLeftCorner<3, 3>();
          const Vector3d e_f = R_pb * (of * (f_s - out.desired_force));
          const Vector3d e_n = R_pb * (of * (f_s - std::min(now_ref.force_N, lim.force_cap_N) * n_b));
          for (int i = 0; i < 3; ++i) {
            err_force[i].push_back(static_cast<float>(std::abs(e_f[i])));
            err_nominal[i].push_back(static_cast<float>(std::abs(e_n[i])));
          }
        }
      }
      // --- recording ------------------------------------------------------------------------------------
      if (cycle % record_every == 0) {
        rec.t.push_back(t);
        put3(rec.pos, P * data.position);
        putq(rec.quat, R_pb * data.rotation);
        put3(rec.force, R_pb * f_s);
        put3(rec.torque, R_pb * t_s);
        put7(rec.q, js.q);
        put7(rec.dq, js.dq);
        put7(rec.tau, js.tau);
        put7(rec.cmd_tau, tau);
        put3(rec.des_pos, P * goal.position);
        putq(rec.des_quat, R_pb * goal.rotation);
        put3(rec.ref_pos, now_ref.position);
        put3(rec.des_force, R_pb * out.desired_force);
        put3(rec.normal, R_pb * n_b);
        rec.phase.push_back(static_cast<double>(phase));
        rec.alpha.push_back(out.alpha);
      }
      if (arm.latest_ultrasound(frame) && frame.index != last_frame && frame.pixels) {
        last_frame = frame.index;
        if (rec.width == 0) {
          rec.width = frame.width;
          rec.height = frame.height;
          rec.spacing_x = frame.spacing_x_m;
          rec.spacing_y = frame.spacing_y_m;
          rec.image_to_probe = frame.image_to_probe;
        }
        if (frame.width == rec.width && frame.height == rec.height) {
          rec.image_t.push_back(frame.t);
          rec.pixels.insert(rec.pixels.end(), frame.pixels,
                            frame.pixels + static_cast<std::size_t>(frame.width) * frame.height);
        }
      }
      // --- command, advance -----------------------------------------------------------------------------
      try {
        arm.command(tau);
      } catch (const SafetyStop&) {
        note(SafetyEventKind::kCommandRefused, t, -1, 0, 0, true);
        throw;
      }
      if (progress && cycle % 100 == 0) {
        ScanProgress pr;
        pr.phase = phase;
        pr.t_s = t;
        pr.fraction = ref_.duration() > 0 ? std::min(1.0, tau_follow / ref_.duration()) : 1.0;
        pr.leg = now_ref.leg;
        pr.legs = ref_.legs;
        pr.force_N = f_s.dot(n_b);
        pr.desired_force_N = goal.force_N;
        pr.position_error_m = (data.position - B * now_ref.position).norm();
        progress(pr);
      }
      arm.wait_cycle();
      ++cycle;
    }
    res.completed = true;
  } catch (const SafetyStop& e) {
    res.safety_stop = true;
    res.stop_reason = e.what();
  } catch (const RuntimeFailure& e) {
    res.stop_reason = e.what();
  }
  // After a stop: brake to rest (at least 0.3 s) if the joint state can be trusted.
  if (!res.completed && arm_ok) {
    BrakeOptions bo;
    bo.min_cycles = 300;
    bo.torque_cap_Nm = torque_cap.minCoeff();
    brake_to_rest(model_, data, arm, bo);
  }
  res.cycles = cycle;
  res.duration_s = rec.t.empty() ? 0.0 : rec.t.back() - rec.t.front();
  res.follow_duration_s = tau_follow;
  res.images = rec.image_t.size();
  finish_statistics(err_pos, res.position_error_m);
  finish_statistics(err_ori, res.orientation_error_deg);
  finish_statistics(err_force, res.force_error_N);
  finish_statistics(err_nominal, res.force_error_nominal_N);
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  res.session = build_session(rec, c, ref_, res.events, res);
  return res;
}

nlohmann::json scan_summary_json(const ScanResult& r, const ReferenceTrajectory& ref, const ScanConfig& c) {
  auto v3 = [](const Vector3d& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
  nlohmann::json events = nlohmann::json::array();
  for (const auto& e : r.events) events.push_back(safety_event_json(e));
  nlohmann::json phases = nlohmann::json::object();
  for (int p = 0; p < 8; ++p) phases[to_string(static_cast<ScanPhase>(p))] = r.phase_start_s[p];
  return {{"format", "robus-scan-summary"},
          {"source", ref.source},
          {"input", ref.input},
          {"frame", "phantom"},
          {"completed", r.completed},
          {"safety_stop", r.safety_stop},
          {"stop_reason", r.stop_reason},
          {"position_error_mean_m", v3(r.position_error_m.mean)},
          {"position_error_p95_m", v3(r.position_error_m.p95)},
          {"orientation_error_mean_deg", v3(r.orientation_error_deg.mean)},
          {"orientation_error_p95_deg", v3(r.orientation_error_deg.p95)},
          {"force_error_mean_N", v3(r.force_error_N.mean)},
          {"force_error_p95_N", v3(r.force_error_N.p95)},
          {"force_error_nominal_mean_N", v3(r.force_error_nominal_N.mean)},
          {"force_error_nominal_p95_N", v3(r.force_error_nominal_N.p95)},
          {"motion_samples", r.position_error_m.samples},
          {"force_samples", r.force_error_N.samples},
          {"peak_force_N", r.peak_force_N},
          {"force_cap_N", c.safety.force_cap_N},
          {"duration_s", r.duration_s},
          {"follow_duration_s", r.follow_duration_s},
          {"reference_duration_s", ref.duration()},
          {"cycles", r.cycles},
          {"images", r.images},
          {"wall_s", r.wall_s},
          {"real_time_factor", r.wall_s > 0 ? r.duration_s / r.wall_s : 0.0},
          {"phase_start_s", phases},
          {"force_modulation", {{"beta_per_m", c.modulation.beta}, {"min_force_N", c.modulation.min_force_N}}},
          {"safety_events", events},
          {"provenance", provenance().to_json()}};
}

}  // namespace robus::scan
