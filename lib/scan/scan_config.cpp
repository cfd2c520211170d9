#include "scan/scan_config.h"

#include <cmath>
#include <functional>
#include <sstream>
#include <vector>

#include "io/json_util.h"
#include "core/errors.h"
#include "io/json_schema.h"
#include "scan/config_reader.h"

namespace robus::scan {

Eigen::Isometry3d ScanConfig::default_tool() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 0.18);
  T.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
  return T;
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
  g.contact_drag_feedforward = 0.8;  // the motion task holds against the tissue's drag (issue 22)
  return g;
}

namespace {

using nlohmann::json;

// The runner's tuning numbers (section "runner").
RunnerOptions read_runner_options(const json& doc, const ConfigReader& r) {
  RunnerOptions o;
  double brake_cycles = o.brake_min_cycles, progress_cycles = o.progress_every_cycles;
  r.numbers(doc, "runner",
            {{"bias_budget_s", &o.bias_budget_s}, {"move_budget_s", &o.move_budget_s},
             {"approach_budget_margin_s", &o.approach_budget_margin_s, ConfigField::kNonNegative},
             {"release_budget_s", &o.release_budget_s}, {"retract_budget_s", &o.retract_budget_s},
             {"run_budget_margin_s", &o.run_budget_margin_s, ConfigField::kNonNegative},
             {"reserve_margin_s", &o.reserve_margin_s, ConfigField::kNonNegative}, {"lift_settle_m", &o.lift_settle_m},
             {"standoff_settle_m", &o.standoff_settle_m}, {"standoff_settle_far_m", &o.standoff_settle_far_m},
             {"standoff_settle_s", &o.standoff_settle_s, ConfigField::kNonNegative},
             {"stall_detect_s", &o.stall_detect_s},
             {"rest_speed_m_per_s", &o.rest_speed_m_per_s},
             {"force_ramp_timeout_s", &o.force_ramp_timeout_s, ConfigField::kNonNegative},
             {"posture_accel_rad_per_s2", &o.posture_accel_rad_per_s2},
             {"posture_jerk_rad_per_s3", &o.posture_jerk_rad_per_s3}, {"pose_recenter_rad", &o.pose_recenter_rad},
             {"brake_min_cycles", &brake_cycles, ConfigField::kNonNegative}, {"progress_every_cycles", &progress_cycles}});
  o.brake_min_cycles = static_cast<int>(brake_cycles);
  o.progress_every_cycles = static_cast<int>(progress_cycles);
  if (o.standoff_settle_far_m < o.standoff_settle_m)
    r.fail("runner.standoff_settle_far_m must be at least runner.standoff_settle_m");
  if (o.progress_every_cycles < 1) r.fail("runner.progress_every_cycles must be at least 1");
  if (o.pose_recenter_rad > 0.5) r.fail("runner.pose_recenter_rad must be at most 0.5");
  return o;
}

// "compensation": the observer, the friction feed-forward (the sigmoid model only: none,
// panda_identified or sigmoid with friction_phi1/2/3) and the configured tool.
void read_compensation(const json& doc, const ConfigReader& r, control::DisturbanceCompensationOptions& o) {
  r.numbers(doc, "compensation",
            {{"observer_gain_per_s", &o.observer_gain_per_s},
             {"observer_limit_fraction", &o.observer_limit_fraction, ConfigField::kNonNegative},
             {"tool_mass_kg", &o.tool_mass_kg, ConfigField::kNonNegative}});
  if (!doc.contains("compensation")) return;
  const json& js = doc.at("compensation");
  if (js.contains("disturbance_observer")) o.disturbance_observer = js.at("disturbance_observer").get<bool>();
  if (js.contains("observer_in_contact")) o.observer_in_contact = js.at("observer_in_contact").get<bool>();
  if (js.contains("friction_compensation")) o.friction_compensation = js.at("friction_compensation").get<bool>();
  if (js.contains("friction_model")) {
    const std::string name = js.at("friction_model").get<std::string>();
    if (name == "stribeck" || !robot::parse_joint_friction_model(name.c_str(), o.friction))
      r.fail("compensation.friction_model must be none, panda_identified or sigmoid (got '" + name + "')");
  }
  r.joint_values(doc, "compensation", "friction_phi1", o.friction.phi1);
  r.joint_values(doc, "compensation", "friction_phi2", o.friction.phi2);
  r.joint_values(doc, "compensation", "friction_phi3", o.friction.phi3, ConfigField::kAny);
  if (js.contains("tool_com_m"))
    for (int i = 0; i < 3; ++i) o.tool_com_m[i] = js.at("tool_com_m").at(i).get<double>();
  if (!o.tool_com_m.allFinite()) r.fail("compensation.tool_com_m is not finite");
  if (o.observer_limit_fraction > 1.0) r.fail("compensation.observer_limit_fraction must be at most 1");
}

std::vector<double> joint_list(const Eigen::Matrix<double, 7, 1>& v) { return {v.data(), v.data() + 7}; }

}  // namespace

ScanConfig parse_scan_config(const json& doc, const std::string& path) {
  io::validate_input_json(doc, "scan-config", path);
  ConfigReader r(path);
  ScanConfig c;
  c.source = doc;
  if (doc.contains("tool")) c.tool = r.pose(doc.at("tool"), "tool");
  if (doc.contains("phantom_in_base")) {
    c.base_from_phantom = r.pose(doc.at("phantom_in_base"), "phantom_in_base");
    c.calibration_given = true;
  }
  if (doc.contains("image_to_probe") && !doc.at("image_to_probe").is_null())
    c.image_to_probe = r.pose(doc.at("image_to_probe"), "image_to_probe");
  auto& g = c.gains;
  r.numbers(doc, "gains",
            {{"kp_motion_translation", &g.kp_motion_translation}, {"kv_motion_translation", &g.kv_motion_translation},
             {"kp_motion_rotation", &g.kp_motion_rotation}, {"kv_motion_rotation", &g.kv_motion_rotation},
             {"kp_force", &g.kp_force, ConfigField::kNonNegative}, {"ki_force", &g.ki_force, ConfigField::kNonNegative},
             {"kv_force", &g.kv_force, ConfigField::kNonNegative}, {"kp_posture", &g.kp_posture, ConfigField::kNonNegative},
             {"kv_posture", &g.kv_posture, ConfigField::kNonNegative}, {"integral_limit_N_s", &g.integral_limit_N_s},
             {"contact_drag_feedforward", &g.contact_drag_feedforward, ConfigField::kNonNegative},
             {"contact_drag_limit_ratio", &g.contact_drag_limit_ratio, ConfigField::kNonNegative},
             {"contact_drag_bandwidth_per_s", &g.contact_drag_bandwidth_per_s, ConfigField::kNonNegative}});
  if (g.contact_drag_feedforward > 1.0) r.fail("gains.contact_drag_feedforward must be at most 1");
  r.numbers(doc, "force_modulation",
            {{"beta_per_m", &c.modulation.beta, ConfigField::kNonNegative},
             {"min_force_N", &c.modulation.min_force_N, ConfigField::kNonNegative}});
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
             {"joint_position_margin_rad", &s.joint_position_margin_rad, ConfigField::kNonNegative},
             {"planning_joint_margin_rad", &s.planning_joint_margin_rad, ConfigField::kNonNegative},
             {"joint_velocity_fraction", &s.joint_velocity_fraction},
             {"soft_velocity_fraction", &s.soft_velocity_fraction},
             {"soft_velocity_damping_Nms", &s.soft_velocity_damping_Nms, ConfigField::kNonNegative}, {"torque_fraction", &s.torque_fraction},
             {"stale_sensor_s", &s.stale_sensor_s}, {"image_timeout_s", &s.image_timeout_s}});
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
            {{"clearance_m", &k.clearance_m, ConfigField::kNonNegative}, {"standoff_m", &k.standoff_m, ConfigField::kNonNegative}, {"approach_speed_m_per_s", &k.approach_speed_m_per_s},
             {"contact_threshold_N", &k.contact_threshold_N}, {"max_approach_m", &k.max_approach_m},
             {"settle_force_tolerance_N", &k.settle_force_tolerance_N}, {"retract_m", &k.retract_m, ConfigField::kNonNegative},
             {"ft_bias_samples", &bias_samples}});
  k.ft_bias_samples = static_cast<int>(bias_samples);
  double window = c.replay.pod_window;
  r.numbers(doc, "replay",
            {{"pod_window", &window}, {"contact_on_N", &c.replay.contact_on_N}, {"contact_off_N", &c.replay.contact_off_N},
             {"pose_smoothing_s", &c.replay.pose_smoothing_s, ConfigField::kNonNegative},
             {"max_normal_deviation_rad", &c.replay.max_normal_deviation_rad}});
  c.replay.pod_window = static_cast<int>(window);
  c.runner = read_runner_options(doc, r);
  read_compensation(doc, r, c.compensation);
  c.compensation_friction_given = doc.contains("compensation") && doc.at("compensation").contains("friction_model");
  if (doc.contains("tip_link")) c.tip_link = doc.at("tip_link").get<std::string>();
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
  return c;
}

control::DisturbanceCompensationOptions ScanConfig::default_compensation() {
  control::DisturbanceCompensationOptions o;
  o.friction = robot::JointFrictionParameters::panda_identified();
  return o;
}

ScanConfig read_scan_config(const std::string& path) { return parse_scan_config(io::read_json_file(path), path); }

json scan_config_json(const ScanConfig& c) {
  const auto& g = c.gains;
  const auto& s = c.safety;
  const auto& k = c.contact;
  const auto& o = c.runner;
  return {
      {"format", "robus-scan-config"},
      {"format_version", "1.0"},
      {"tool", pose_json(c.tool)},
      {"phantom_in_base", pose_json(c.base_from_phantom)},
      {"image_to_probe", c.image_to_probe ? pose_json(*c.image_to_probe) : json()},
      {"gains",
       {{"kp_motion_translation", g.kp_motion_translation}, {"kv_motion_translation", g.kv_motion_translation},
        {"kp_motion_rotation", g.kp_motion_rotation}, {"kv_motion_rotation", g.kv_motion_rotation},
        {"kp_force", g.kp_force}, {"ki_force", g.ki_force}, {"kv_force", g.kv_force},
        {"kp_posture", g.kp_posture}, {"kv_posture", g.kv_posture}, {"integral_limit_N_s", g.integral_limit_N_s},
        {"contact_drag_feedforward", g.contact_drag_feedforward}, {"contact_drag_limit_ratio", g.contact_drag_limit_ratio},
        {"contact_drag_bandwidth_per_s", g.contact_drag_bandwidth_per_s}}},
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
        {"stale_sensor_s", s.stale_sensor_s}, {"image_timeout_s", s.image_timeout_s}, {"workspace_min_m", io::json_vector(s.workspace_min_m)},
        {"workspace_max_m", io::json_vector(s.workspace_max_m)}}},
      {"contact",
       {{"clearance_m", k.clearance_m}, {"standoff_m", k.standoff_m}, {"approach_speed_m_per_s", k.approach_speed_m_per_s},
        {"contact_threshold_N", k.contact_threshold_N}, {"max_approach_m", k.max_approach_m},
        {"settle_force_tolerance_N", k.settle_force_tolerance_N}, {"retract_m", k.retract_m},
        {"ft_bias_samples", k.ft_bias_samples}}},
      {"replay",
       {{"pod_window", c.replay.pod_window}, {"contact_on_N", c.replay.contact_on_N},
        {"contact_off_N", c.replay.contact_off_N}, {"pose_smoothing_s", c.replay.pose_smoothing_s},
        {"max_normal_deviation_rad", c.replay.max_normal_deviation_rad}}},
      {"runner",
       {{"bias_budget_s", o.bias_budget_s}, {"move_budget_s", o.move_budget_s},
        {"approach_budget_margin_s", o.approach_budget_margin_s}, {"release_budget_s", o.release_budget_s},
        {"retract_budget_s", o.retract_budget_s}, {"run_budget_margin_s", o.run_budget_margin_s},
        {"reserve_margin_s", o.reserve_margin_s}, {"lift_settle_m", o.lift_settle_m},
        {"standoff_settle_m", o.standoff_settle_m}, {"standoff_settle_far_m", o.standoff_settle_far_m},
        {"standoff_settle_s", o.standoff_settle_s}, {"rest_speed_m_per_s", o.rest_speed_m_per_s},
        {"stall_detect_s", o.stall_detect_s},
        {"force_ramp_timeout_s", o.force_ramp_timeout_s}, {"posture_accel_rad_per_s2", o.posture_accel_rad_per_s2},
        {"posture_jerk_rad_per_s3", o.posture_jerk_rad_per_s3}, {"pose_recenter_rad", o.pose_recenter_rad},
        {"brake_min_cycles", o.brake_min_cycles}, {"progress_every_cycles", o.progress_every_cycles}}},
      {"compensation",
       {{"disturbance_observer", c.compensation.disturbance_observer},
        {"observer_gain_per_s", c.compensation.observer_gain_per_s},
        {"observer_limit_fraction", c.compensation.observer_limit_fraction},
        {"observer_in_contact", c.compensation.observer_in_contact},
        {"friction_compensation", c.compensation.friction_compensation},
        {"friction_model", robot::joint_friction_model_name(c.compensation.friction)},
        {"friction_phi1", joint_list(c.compensation.friction.phi1)},
        {"friction_phi2", joint_list(c.compensation.friction.phi2)},
        {"friction_phi3", joint_list(c.compensation.friction.phi3)},
        {"tool_mass_kg", c.compensation.tool_mass_kg},
        {"tool_com_m", io::json_vector(c.compensation.tool_com_m)}}},
      {"tip_link", c.tip_link},
      {"record_rate_hz", c.record_rate_hz}};
}

}  // namespace robus::scan
