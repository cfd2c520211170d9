#include "scan/scan_recording.h"

#include <algorithm>
#include <cmath>

#include "scan/config_reader.h"

namespace robus::scan {

using control::Vector7d;
using Eigen::Matrix3d;
using Eigen::Vector3d;

namespace {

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

}  // namespace

ExpectedImages expected_images(const arm::ImageSource* source) {
  ExpectedImages e;
  if (!source) return e;
  const arm::UltrasoundStreamInfo stream = source->stream_info();
  e.images = stream.present;
  e.rate_hz = stream.rate_hz;
  e.frame_bytes = stream.present ? static_cast<std::size_t>(stream.width) * stream.height : 0;
  return e;
}

RecordingCapacity recording_capacity(double expected_s, double dt, int record_every, const ExpectedImages& images) {
  RecordingCapacity c;
  c.rows = static_cast<std::size_t>(expected_s / (dt * record_every)) + 16;
  const std::size_t frames = static_cast<std::size_t>(expected_s * std::max(1.0, images.rate_hz)) + 16;
  c.frames = images.images ? frames : 0;
  c.frame_bytes = images.images ? images.frame_bytes : 0;
  return c;
}

int record_every_cycles(double record_rate_hz, double dt) {
  return std::max(1, static_cast<int>(std::lround(1.0 / (record_rate_hz * dt))));
}

void Recorder::reserve(const RecordingCapacity& capacity) {
  const std::size_t n = capacity.rows;
  for (auto* v : {&t, &phase, &alpha}) v->reserve(n);
  for (auto* v : {&pos, &force, &torque, &des_pos, &ref_pos, &des_force, &normal, &pos_err, &ori_err, &force_err})
    v->reserve(3 * n);
  for (auto* v : {&quat, &des_quat}) v->reserve(4 * n);
  for (auto* v : {&q, &dq, &tau, &cmd_tau}) v->reserve(7 * n);
  image_t.reserve(capacity.frames);
  pixels.reserve(capacity.frames * capacity.frame_bytes);
}

void Recorder::add_cycle(double time, const control::RobotData& data, const Vector3d& f_s, const Vector3d& t_s,
                         const arm::JointState& js, const Vector7d& tau_cmd, const control::TaskGoal& goal,
                         const ReferenceSample& ref, const Vector3d& desired_force, const Vector3d& n_b,
                         double phase_value, double alpha_value, const PhantomFrame& f,
                         const TrackingErrors& errors) {
  t.push_back(time);
  put3(pos, f.P * data.position);
  putq(quat, f.R_pb * data.rotation);
  put3(force, f.R_pb * f_s);
  put3(torque, f.R_pb * t_s);
  put7(q, js.q);
  put7(dq, js.dq);
  put7(tau, js.tau);
  put7(cmd_tau, tau_cmd);
  put3(des_pos, f.P * goal.position);
  putq(des_quat, f.R_pb * goal.rotation);
  put3(ref_pos, ref.position);
  put3(des_force, f.R_pb * desired_force);
  put3(normal, f.R_pb * n_b);
  phase.push_back(phase_value);
  alpha.push_back(alpha_value);
  put3(pos_err, errors.position_m);
  put3(ori_err, errors.orientation_deg);
  put3(force_err, errors.force_N);
}

void Recorder::add_image(const arm::UltrasoundFrame& frame) {
  if (frame.index == last_frame_ || !frame.pixels) return;
  last_frame_ = frame.index;
  if (width == 0) {
    width = frame.width;
    height = frame.height;
    spacing_x = frame.spacing_x_m;
    spacing_y = frame.spacing_y_m;
    image_to_probe = frame.image_to_probe;
  }
  if (frame.width == width && frame.height == height) {
    image_t.push_back(frame.t);
    pixels.insert(pixels.end(), frame.pixels, frame.pixels + static_cast<std::size_t>(frame.width) * frame.height);
  }
}

namespace {

void add_robot_streams(const Recorder& r, io::Session& s) {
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
}

io::CommandStream command_stream(const Recorder& r) {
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
  // The projected errors that the summary's means and p95 are taken of (lib/scan/tracking_statistics.h).
  cmd.channels["position_error"] = as_matrix(r.pos_err, 3);
  cmd.units["position_error"] =
      "m, phantom axes, motion-space projected position error, signed; NaN outside the follow phase";
  cmd.channels["orientation_error"] = as_matrix(r.ori_err, 3);
  cmd.units["orientation_error"] =
      "deg, phantom axes, motion-space orientation error, signed; NaN outside the follow phase";
  cmd.channels["force_error"] = as_matrix(r.force_err, 3);
  cmd.units["force_error"] =
      "N, phantom axes, force-space error against the desired force, signed; NaN outside the follow phase "
      "or out of contact";
  return cmd;
}

void add_metadata(const ScanConfig& config, const ReferenceTrajectory& ref, const std::vector<SafetyEvent>& events,
                  const ScanResult& result, io::Session& s) {
  nlohmann::json ev = nlohmann::json::array();
  for (const auto& e : events) ev.push_back(safety_event_json(e));
  s.metadata["safety_events"] = ev;
  s.metadata["configuration"] = scan_config_json(config);
  s.metadata["calibration"] = {{"phantom_in_base", pose_json(config.base_from_phantom)}};
  s.metadata["scan"] = {{"source", ref.source},       {"input", ref.input},
                        {"completed", result.completed}, {"safety_stop", result.safety_stop},
                        {"stop_reason", result.stop_reason}, {"phase_start_s", phase_start_json(result)}};
}

}  // namespace

io::Session build_session(const Recorder& r, const ScanConfig& config, const ReferenceTrajectory& ref,
                          const std::vector<SafetyEvent>& events, const ScanResult& result) {
  io::Session s;
  add_robot_streams(r, s);
  s.commands = command_stream(r);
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
  add_metadata(config, ref, events, result, s);
  return s;
}

}  // namespace robus::scan
