#include "scan/scan_config.h"

#include <cmath>
#include <functional>
#include <sstream>
#include <vector>

#include "core/errors.h"
#include "io/json_schema.h"
#include "sim/simulated_arm.h"

namespace robus::scan {

Eigen::Isometry3d ScanConfig::default_tool() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 0.18);
  T.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return T;
}

Eigen::Isometry3d ScanConfig::default_base_from_phantom() {
  return sim::SimulatedArmOptions::default_phantom_placement();
}

control::ControllerGains ScanConfig::default_gains() {
  control::ControllerGains g;
  g.kp_motion_translation = 3600.0;
  g.kv_motion_translation = 120.0;
  g.kp_motion_rotation = 3600.0;
  g.kv_motion_rotation = 200.0;  // overdamped: at 120 a fast in-contact plane change went unstable
  g.kp_force = 0.8;
  g.ki_force = 12.0;
  g.kv_force = 40.0;
  return g;
}

namespace {

using nlohmann::json;

// One numeric field of a section: its JSON key, where it goes, and whether it must be > 0.
struct Field {
  const char* key;
  double* value;
  enum Check { kAny, kPositive, kNonNegative } check = kPositive;
};

class Reader {
 public:
  explicit Reader(const std::string& path) : path_(path) {}
  void numbers(const json& doc, const char* section, std::initializer_list<Field> fields) {
    if (!doc.contains(section)) return;
    const json& s = doc.at(section);
    for (const Field& f : fields) {
      if (!s.contains(f.key)) continue;
      const double v = s.at(f.key).get<double>();
      const std::string name = std::string(section) + "." + f.key;
      if (!std::isfinite(v)) fail(name + " is not finite");
      if (f.check == Field::kPositive && !(v > 0.0)) fail(name + " must be > 0 (got " + std::to_string(v) + ")");
      if (f.check == Field::kNonNegative && v < 0.0) fail(name + " must be >= 0 (got " + std::to_string(v) + ")");
      *f.value = v;
    }
  }
  [[noreturn]] void fail(const std::string& what) const { throw InputError(path_, what); }

 private:
  std::string path_;
};

Eigen::Isometry3d read_pose(const json& j, const std::string& name, const Reader& r) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const auto t = j.at("translation_m").get<std::vector<double>>();
  const auto q = j.at("rotation_wxyz").get<std::vector<double>>();
  Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
  const double norm = quat.norm();
  if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-3)
    r.fail(name + ".rotation_wxyz is not a unit quaternion (norm " + std::to_string(norm) + ")");
  T.linear() = quat.normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(t[0], t[1], t[2]);
  if (!T.matrix().allFinite()) r.fail(name + " is not finite");
  return T;
}

json pose_json(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.linear());
  return {{"translation_m", {T.translation().x(), T.translation().y(), T.translation().z()}},
          {"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}}};
}

json vec(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

// The runner's tuning numbers (section "runner").
RunnerOptions read_runner_options(const json& doc, Reader& r) {
  RunnerOptions o;
  double brake_cycles = o.brake_min_cycles, progress_cycles = o.progress_every_cycles;
  r.numbers(doc, "runner",
            {{"bias_budget_s", &o.bias_budget_s}, {"move_budget_s", &o.move_budget_s},
             {"approach_budget_margin_s", &o.approach_budget_margin_s, Field::kNonNegative},
             {"release_budget_s", &o.release_budget_s}, {"retract_budget_s", &o.retract_budget_s},
             {"run_budget_margin_s", &o.run_budget_margin_s, Field::kNonNegative},
             {"reserve_margin_s", &o.reserve_margin_s, Field::kNonNegative}, {"lift_settle_m", &o.lift_settle_m},
             {"standoff_settle_m", &o.standoff_settle_m}, {"standoff_settle_far_m", &o.standoff_settle_far_m},
             {"standoff_settle_s", &o.standoff_settle_s, Field::kNonNegative},
             {"rest_speed_m_per_s", &o.rest_speed_m_per_s},
             {"force_ramp_timeout_s", &o.force_ramp_timeout_s, Field::kNonNegative},
             {"posture_accel_rad_per_s2", &o.posture_accel_rad_per_s2},
             {"posture_jerk_rad_per_s3", &o.posture_jerk_rad_per_s3}, {"pose_recenter_rad", &o.pose_recenter_rad},
             {"brake_min_cycles", &brake_cycles, Field::kNonNegative}, {"progress_every_cycles", &progress_cycles}});
  o.brake_min_cycles = static_cast<int>(brake_cycles);
  o.progress_every_cycles = static_cast<int>(progress_cycles);
  if (o.standoff_settle_far_m < o.standoff_settle_m)
    r.fail("runner.standoff_settle_far_m must be at least runner.standoff_settle_m");
  if (o.progress_every_cycles < 1) r.fail("runner.progress_every_cycles must be at least 1");
  if (o.pose_recenter_rad > 0.5) r.fail("runner.pose_recenter_rad must be at most 0.5");
  return o;
}

}  // namespace

ScanConfig parse_scan_config(const json& doc, const std::string& path) {
  io::validate_input_json(doc, "scan-config", path);
  Reader r(path);
  ScanConfig c;
  c.source = doc;
  if (doc.contains("tool")) c.tool = read_pose(doc.at("tool"), "tool", r);
  if (doc.contains("phantom_in_base")) c.base_from_phantom = read_pose(doc.at("phantom_in_base"), "phantom_in_base", r);
  auto& g = c.gains;
  r.numbers(doc, "gains",
            {{"kp_motion_translation", &g.kp_motion_translation}, {"kv_motion_translation", &g.kv_motion_translation},
             {"kp_motion_rotation", &g.kp_motion_rotation}, {"kv_motion_rotation", &g.kv_motion_rotation},
             {"kp_force", &g.kp_force, Field::kNonNegative}, {"ki_force", &g.ki_force, Field::kNonNegative},
             {"kv_force", &g.kv_force, Field::kNonNegative}, {"kp_posture", &g.kp_posture, Field::kNonNegative},
             {"kv_posture", &g.kv_posture, Field::kNonNegative}, {"integral_limit_N_s", &g.integral_limit_N_s}});
  r.numbers(doc, "force_modulation",
            {{"beta_per_m", &c.modulation.beta, Field::kNonNegative},
             {"min_force_N", &c.modulation.min_force_N, Field::kNonNegative}});
  auto& s = c.safety;
  r.numbers(doc, "safety",
            {{"force_cap_N", &s.force_cap_N}, {"force_stop_N", &s.force_stop_N},
             {"force_rate_N_per_s", &s.force_rate_N_per_s}, {"force_accel_N_per_s2", &s.force_accel_N_per_s2},
             {"force_jerk_N_per_s3", &s.force_jerk_N_per_s3}, {"max_speed_m_per_s", &s.max_speed_m_per_s},
             {"max_accel_m_per_s2", &s.max_accel_m_per_s2}, {"max_jerk_m_per_s3", &s.max_jerk_m_per_s3},
             {"max_angular_speed_rad_per_s", &s.max_angular_speed_rad_per_s},
             {"max_angular_accel_rad_per_s2", &s.max_angular_accel_rad_per_s2},
             {"max_angular_jerk_rad_per_s3", &s.max_angular_jerk_rad_per_s3},
             {"max_joint_speed_rad_per_s", &s.max_joint_speed_rad_per_s},
             {"max_joint_accel_rad_per_s2", &s.max_joint_accel_rad_per_s2},
             {"max_joint_jerk_rad_per_s3", &s.max_joint_jerk_rad_per_s3},
             {"posture_speed_rad_per_s", &s.posture_speed_rad_per_s},
             {"joint_position_margin_rad", &s.joint_position_margin_rad, Field::kNonNegative},
             {"planning_joint_margin_rad", &s.planning_joint_margin_rad, Field::kNonNegative},
             {"joint_velocity_fraction", &s.joint_velocity_fraction},
             {"soft_velocity_fraction", &s.soft_velocity_fraction},
             {"soft_velocity_damping_Nms", &s.soft_velocity_damping_Nms, Field::kNonNegative}, {"torque_fraction", &s.torque_fraction},
             {"stale_sensor_s", &s.stale_sensor_s}});
  if (doc.contains("safety")) {
    const json& js = doc.at("safety");
    for (int i = 0; i < 3; ++i) {
      if (js.contains("workspace_min_m")) s.workspace_min_m[i] = js.at("workspace_min_m").at(i).get<double>();
      if (js.contains("workspace_max_m")) s.workspace_max_m[i] = js.at("workspace_max_m").at(i).get<double>();
    }
  }
  auto& k = c.contact;
  double bias_samples = k.ft_bias_samples;
  r.numbers(doc, "contact",
            {{"clearance_m", &k.clearance_m, Field::kNonNegative}, {"standoff_m", &k.standoff_m, Field::kNonNegative}, {"approach_speed_m_per_s", &k.approach_speed_m_per_s},
             {"contact_threshold_N", &k.contact_threshold_N}, {"max_approach_m", &k.max_approach_m},
             {"settle_force_tolerance_N", &k.settle_force_tolerance_N}, {"retract_m", &k.retract_m, Field::kNonNegative},
             {"ft_bias_samples", &bias_samples}});
  k.ft_bias_samples = static_cast<int>(bias_samples);
  double window = c.replay.pod_window;
  r.numbers(doc, "replay",
            {{"pod_window", &window}, {"contact_on_N", &c.replay.contact_on_N}, {"contact_off_N", &c.replay.contact_off_N},
             {"pose_smoothing_s", &c.replay.pose_smoothing_s, Field::kNonNegative},
             {"max_normal_deviation_rad", &c.replay.max_normal_deviation_rad}});
  c.replay.pod_window = static_cast<int>(window);
  auto& m = c.sim;
  double w = m.image_width, h = m.image_height, seed = static_cast<double>(m.seed);
  r.numbers(doc, "sim",
            {{"image_rate_hz", &m.image_rate_hz}, {"image_width", &w}, {"image_height", &h},
             {"seed", &seed, Field::kNonNegative}, {"joint_damping", &m.joint_damping, Field::kNonNegative},
             {"joint_friction", &m.joint_friction, Field::kNonNegative},
             {"payload_error_kg", &m.payload_error_kg, Field::kNonNegative},
             {"torque_noise_Nm", &m.torque_noise_Nm, Field::kNonNegative},
             {"fault_ft_nonfinite_at_s", &m.fault_ft_nonfinite_at_s, Field::kAny},
             {"fault_ft_freeze_at_s", &m.fault_ft_freeze_at_s, Field::kAny}});
  m.image_width = static_cast<int>(w);
  m.image_height = static_cast<int>(h);
  m.seed = static_cast<std::uint64_t>(seed);
  if (doc.contains("sim")) {
    const json& js = doc.at("sim");
    if (js.contains("images")) m.images = js.at("images").get<bool>();
    if (js.contains("initial_q_rad"))
      for (int i = 0; i < 7; ++i) m.initial_q[i] = js.at("initial_q_rad").at(i).get<double>();
  }
  c.runner = read_runner_options(doc, r);
  if (doc.contains("record_rate_hz")) c.record_rate_hz = doc.at("record_rate_hz").get<double>();

  // Relations between fields.
  if (s.force_stop_N <= s.force_cap_N) r.fail("safety.force_stop_N must be above safety.force_cap_N");
  if (c.modulation.min_force_N > s.force_cap_N) r.fail("force_modulation.min_force_N is above safety.force_cap_N");
  if (k.contact_threshold_N >= s.force_cap_N) r.fail("contact.contact_threshold_N must be below safety.force_cap_N");
  if (c.replay.contact_off_N > c.replay.contact_on_N) r.fail("replay.contact_off_N must not exceed replay.contact_on_N");
  if (s.soft_velocity_fraction >= s.joint_velocity_fraction)
    r.fail("safety.soft_velocity_fraction must be below safety.joint_velocity_fraction");
  if (s.joint_velocity_fraction > 1.0 || s.torque_fraction > 1.0)
    r.fail("safety.joint_velocity_fraction and safety.torque_fraction must be at most 1");
  if (s.planning_joint_margin_rad < s.joint_position_margin_rad)
    r.fail("safety.planning_joint_margin_rad must be at least safety.joint_position_margin_rad");
  if ((s.workspace_max_m - s.workspace_min_m).minCoeff() <= 0.0) r.fail("safety.workspace_min_m must be below workspace_max_m");
  if (!(c.record_rate_hz > 0.0 && c.record_rate_hz <= 1000.0)) r.fail("record_rate_hz must be in (0, 1000]");
  if (k.ft_bias_samples < 1) r.fail("contact.ft_bias_samples must be at least 1");
  if (c.replay.pod_window < 3) r.fail("replay.pod_window must be at least 3");
  if (m.image_width < 16 || m.image_height < 16 || m.image_width > 2048 || m.image_height > 2048)
    r.fail("sim.image_width and sim.image_height must be in [16, 2048]");
  if (!m.initial_q.allFinite()) r.fail("sim.initial_q_rad is not finite");
  return c;
}

ScanConfig read_scan_config(const std::string& path) { return parse_scan_config(io::read_json_file(path), path); }

json scan_config_json(const ScanConfig& c) {
  const auto& g = c.gains;
  const auto& s = c.safety;
  const auto& k = c.contact;
  const auto& m = c.sim;
  const auto& o = c.runner;
  std::vector<double> q0(m.initial_q.data(), m.initial_q.data() + 7);
  return {
      {"format", "robus-scan-config"},
      {"format_version", "1.0"},
      {"tool", pose_json(c.tool)},
      {"phantom_in_base", pose_json(c.base_from_phantom)},
      {"gains",
       {{"kp_motion_translation", g.kp_motion_translation}, {"kv_motion_translation", g.kv_motion_translation},
        {"kp_motion_rotation", g.kp_motion_rotation}, {"kv_motion_rotation", g.kv_motion_rotation},
        {"kp_force", g.kp_force}, {"ki_force", g.ki_force}, {"kv_force", g.kv_force},
        {"kp_posture", g.kp_posture}, {"kv_posture", g.kv_posture}, {"integral_limit_N_s", g.integral_limit_N_s}}},
      {"force_modulation", {{"beta_per_m", c.modulation.beta}, {"min_force_N", c.modulation.min_force_N}}},
      {"safety",
       {{"force_cap_N", s.force_cap_N}, {"force_stop_N", s.force_stop_N}, {"force_rate_N_per_s", s.force_rate_N_per_s},
        {"force_accel_N_per_s2", s.force_accel_N_per_s2}, {"force_jerk_N_per_s3", s.force_jerk_N_per_s3},
        {"max_speed_m_per_s", s.max_speed_m_per_s}, {"max_accel_m_per_s2", s.max_accel_m_per_s2},
        {"max_jerk_m_per_s3", s.max_jerk_m_per_s3}, {"max_angular_speed_rad_per_s", s.max_angular_speed_rad_per_s},
        {"max_angular_accel_rad_per_s2", s.max_angular_accel_rad_per_s2},
        {"max_angular_jerk_rad_per_s3", s.max_angular_jerk_rad_per_s3},
        {"max_joint_speed_rad_per_s", s.max_joint_speed_rad_per_s},
        {"max_joint_accel_rad_per_s2", s.max_joint_accel_rad_per_s2},
        {"max_joint_jerk_rad_per_s3", s.max_joint_jerk_rad_per_s3},
        {"posture_speed_rad_per_s", s.posture_speed_rad_per_s},
        {"joint_position_margin_rad", s.joint_position_margin_rad},
        {"planning_joint_margin_rad", s.planning_joint_margin_rad},
        {"joint_velocity_fraction", s.joint_velocity_fraction},
        {"soft_velocity_fraction", s.soft_velocity_fraction},
        {"soft_velocity_damping_Nms", s.soft_velocity_damping_Nms}, {"torque_fraction", s.torque_fraction},
        {"stale_sensor_s", s.stale_sensor_s}, {"workspace_min_m", vec(s.workspace_min_m)},
        {"workspace_max_m", vec(s.workspace_max_m)}}},
      {"contact",
       {{"clearance_m", k.clearance_m}, {"standoff_m", k.standoff_m}, {"approach_speed_m_per_s", k.approach_speed_m_per_s},
        {"contact_threshold_N", k.contact_threshold_N}, {"max_approach_m", k.max_approach_m},
        {"settle_force_tolerance_N", k.settle_force_tolerance_N}, {"retract_m", k.retract_m},
        {"ft_bias_samples", k.ft_bias_samples}}},
      {"replay",
       {{"pod_window", c.replay.pod_window}, {"contact_on_N", c.replay.contact_on_N},
        {"contact_off_N", c.replay.contact_off_N}, {"pose_smoothing_s", c.replay.pose_smoothing_s},
        {"max_normal_deviation_rad", c.replay.max_normal_deviation_rad}}},
      {"sim",
       {{"images", m.images}, {"image_rate_hz", m.image_rate_hz}, {"image_width", m.image_width},
        {"image_height", m.image_height}, {"seed", m.seed}, {"initial_q_rad", q0},
        {"joint_damping", m.joint_damping}, {"joint_friction", m.joint_friction},
        {"payload_error_kg", m.payload_error_kg}, {"torque_noise_Nm", m.torque_noise_Nm},
        {"fault_ft_nonfinite_at_s", m.fault_ft_nonfinite_at_s}, {"fault_ft_freeze_at_s", m.fault_ft_freeze_at_s}}},
      {"runner",
       {{"bias_budget_s", o.bias_budget_s}, {"move_budget_s", o.move_budget_s},
        {"approach_budget_margin_s", o.approach_budget_margin_s}, {"release_budget_s", o.release_budget_s},
        {"retract_budget_s", o.retract_budget_s}, {"run_budget_margin_s", o.run_budget_margin_s},
        {"reserve_margin_s", o.reserve_margin_s}, {"lift_settle_m", o.lift_settle_m},
        {"standoff_settle_m", o.standoff_settle_m}, {"standoff_settle_far_m", o.standoff_settle_far_m},
        {"standoff_settle_s", o.standoff_settle_s}, {"rest_speed_m_per_s", o.rest_speed_m_per_s},
        {"force_ramp_timeout_s", o.force_ramp_timeout_s}, {"posture_accel_rad_per_s2", o.posture_accel_rad_per_s2},
        {"posture_jerk_rad_per_s3", o.posture_jerk_rad_per_s3}, {"pose_recenter_rad", o.pose_recenter_rad},
        {"brake_min_cycles", o.brake_min_cycles}, {"progress_every_cycles", o.progress_every_cycles}}},
      {"record_rate_hz", c.record_rate_hz}};
}

}  // namespace robus::scan
