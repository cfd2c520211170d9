#include "bench/simulated_bench.h"

#include <cmath>
#include <stdexcept>
#include <vector>

#include "core/errors.h"
#include "core/log.h"
#include "scan/config_reader.h"

namespace robus::bench {

namespace {

void read_friction_model(const nlohmann::json& doc, const scan::ConfigReader& r, SimulatedBenchConfig& m) {
  r.joint_values(doc, "sim", "joint_friction", m.joint_friction);
  if (!doc.contains("sim")) return;
  const nlohmann::json& js = doc.at("sim");
  m.friction_given = js.contains("friction_model");
  if (js.contains("friction_model") &&
      !robot::parse_joint_friction_model(js.at("friction_model").get<std::string>().c_str(), m.friction))
    r.fail("sim.friction_model must be none, panda_identified, sigmoid or stribeck (got '" +
           js.at("friction_model").get<std::string>() + "')");
  robot::JointFrictionParameters& f = m.friction;
  using F = scan::ConfigField;
  r.joint_values(doc, "sim", "friction_phi1", f.phi1);
  r.joint_values(doc, "sim", "friction_phi2", f.phi2);
  r.joint_values(doc, "sim", "friction_phi3", f.phi3, F::kAny);
  r.joint_values(doc, "sim", "coulomb_friction_Nm", f.coulomb_Nm);
  r.joint_values(doc, "sim", "static_friction_Nm", f.static_Nm);
  r.joint_values(doc, "sim", "stribeck_velocity_rad_per_s", f.stribeck_velocity_rad_per_s, F::kPositive);
  r.joint_values(doc, "sim", "viscous_friction_Nms", f.viscous_Nms);
  if (f.model == robot::JointFrictionModel::kStribeck && (f.static_Nm - f.coulomb_Nm).minCoeff() < 0.0)
    r.fail("sim.static_friction_Nm must be at least sim.coulomb_friction_Nm on every joint");
}

std::vector<double> joint_list(const robot::JointVector& v) { return {v.data(), v.data() + 7}; }

}  // namespace

SimulatedBenchConfig read_bench_config(const scan::ScanConfig& config, const std::string& path) {
  SimulatedBenchConfig m;
  const nlohmann::json& doc = config.source;
  if (!doc.is_object()) return m;
  const scan::ConfigReader r(path);
  using F = scan::ConfigField;
  double w = m.image_width, h = m.image_height, seed = static_cast<double>(m.seed), latency = 0.0;
  r.numbers(doc, "sim",
            {{"image_rate_hz", &m.image_rate_hz}, {"image_width", &w}, {"image_height", &h},
             {"seed", &seed, F::kNonNegative}, {"joint_damping", &m.joint_damping, F::kNonNegative},
             {"payload_error_kg", &m.payload_error_kg, F::kAny}, {"command_latency_cycles", &latency, F::kNonNegative},
             {"ft_bias_drift_N_per_s", &m.ft_bias_drift_N_per_s, F::kNonNegative},
             {"torque_noise_Nm", &m.torque_noise_Nm, F::kNonNegative},
             {"fault_ft_nonfinite_at_s", &m.fault_ft_nonfinite_at_s, F::kAny},
             {"fault_ft_freeze_at_s", &m.fault_ft_freeze_at_s, F::kAny}});
  m.image_width = static_cast<int>(w);
  m.image_height = static_cast<int>(h);
  m.seed = static_cast<std::uint64_t>(seed);
  if (latency > 100.0 || latency != std::floor(latency)) r.fail("sim.command_latency_cycles must be an integer in [0, 100]");
  m.command_latency_cycles = static_cast<int>(latency);
  if (m.payload_error_kg < -5.0 || m.payload_error_kg > 5.0) r.fail("sim.payload_error_kg must be in [-5, 5] kg");
  read_friction_model(doc, r, m);
  if (doc.contains("sim")) {
    const nlohmann::json& js = doc.at("sim");
    if (js.contains("images")) m.images = js.at("images").get<bool>();
    if (js.contains("initial_q_rad"))
      for (int i = 0; i < 7; ++i) m.initial_q[i] = js.at("initial_q_rad").at(i).get<double>();
    if (js.contains("fault_phantom_offset_m"))
      for (int i = 0; i < 3; ++i) m.fault_phantom_offset_m[i] = js.at("fault_phantom_offset_m").at(i).get<double>();
  }
  if (m.image_width < 16 || m.image_height < 16 || m.image_width > 2048 || m.image_height > 2048)
    r.fail("sim.image_width and sim.image_height must be in [16, 2048]");
  if (!m.initial_q.allFinite()) r.fail("sim.initial_q_rad is not finite");
  if (!m.fault_phantom_offset_m.allFinite()) r.fail("sim.fault_phantom_offset_m is not finite");
  return m;
}

nlohmann::json bench_config_json(const SimulatedBenchConfig& m) {
  const std::vector<double> q0(m.initial_q.data(), m.initial_q.data() + 7);
  return {{"images", m.images},
          {"image_rate_hz", m.image_rate_hz},
          {"image_width", m.image_width},
          {"image_height", m.image_height},
          {"seed", m.seed},
          {"initial_q_rad", q0},
          {"joint_damping", m.joint_damping},
          {"joint_friction", joint_list(m.joint_friction)},
          {"friction_model", robot::joint_friction_model_name(m.friction)},
          {"friction_phi1", joint_list(m.friction.phi1)},
          {"friction_phi2", joint_list(m.friction.phi2)},
          {"friction_phi3", joint_list(m.friction.phi3)},
          {"coulomb_friction_Nm", joint_list(m.friction.coulomb_Nm)},
          {"static_friction_Nm", joint_list(m.friction.static_Nm)},
          {"stribeck_velocity_rad_per_s", joint_list(m.friction.stribeck_velocity_rad_per_s)},
          {"viscous_friction_Nms", joint_list(m.friction.viscous_Nms)},
          {"payload_error_kg", m.payload_error_kg},
          {"command_latency_cycles", m.command_latency_cycles},
          {"ft_bias_drift_N_per_s", m.ft_bias_drift_N_per_s},
          {"torque_noise_Nm", m.torque_noise_Nm},
          {"fault_ft_nonfinite_at_s", m.fault_ft_nonfinite_at_s},
          {"fault_ft_freeze_at_s", m.fault_ft_freeze_at_s},
          {"fault_phantom_offset_m", {m.fault_phantom_offset_m.x(), m.fault_phantom_offset_m.y(),
                                      m.fault_phantom_offset_m.z()}}};
}

Eigen::Isometry3d phantom_placement() { return sim::SimulatedArmOptions::default_phantom_placement(); }

void apply_bench_calibration(scan::ScanConfig& config) {
  if (!config.calibration_given) config.base_from_phantom = phantom_placement();
}

scan::ScanConfig default_bench_scan_config() {
  scan::ScanConfig c = scan::parse_scan_config(nlohmann::json::object(), "<defaults>");
  apply_bench_calibration(c);
  return c;
}

nlohmann::json effective_config_json(const scan::ScanConfig& config, const SimulatedBenchConfig& bench) {
  nlohmann::json j = scan::scan_config_json(config);
  j["sim"] = bench_config_json(bench);
  return j;
}

ToolConfiguration read_tool_configuration(const std::string& config_file, const std::string& tip_link) {
  ToolConfiguration c;
  c.scan = config_file.empty() ? scan::parse_scan_config(nlohmann::json::object(), "<defaults>")
                               : scan::read_scan_config(config_file);
  apply_bench_calibration(c.scan);
  if (!tip_link.empty()) c.scan.tip_link = tip_link;
  c.bench = read_bench_config(c.scan, config_file.empty() ? "<defaults>" : config_file);
  return c;
}

void apply_robot_defaults(ToolConfiguration& c, const std::string& robot_name) {
  const bool panda = robot_name == "panda";
  if (panda && !c.bench.friction_given) c.bench.friction = robot::JointFrictionParameters::panda_identified();
  if (!panda && !c.scan.compensation_friction_given &&
      c.scan.compensation.friction.model != robot::JointFrictionModel::kNone) {
    c.scan.compensation.friction = robot::JointFrictionParameters{};
    log::info("compensation.friction_model: none for the arm '", robot_name,
              "' (the default, Gaz et al.'s identified friction, is the Panda's; configure this arm's friction to feed it forward)");
  }
}

sim::SimulatedArmOptions simulated_arm_options(const scan::ScanConfig& config, const SimulatedBenchConfig& bench) {
  sim::SimulatedArmOptions so;
  so.tool = config.tool;
  so.tip_link = config.tip_link;
  so.base_from_phantom = config.base_from_phantom;
  so.base_from_phantom.translation() += bench.fault_phantom_offset_m;  // where the phantom really is
  so.initial_q = bench.initial_q;
  so.initial_q_margin_rad = config.safety.joint_position_margin_rad;
  so.joint_damping = bench.joint_damping;
  so.joint_friction = bench.joint_friction;
  so.friction = bench.friction;
  so.payload_error_kg = bench.payload_error_kg;
  so.command_latency_cycles = bench.command_latency_cycles;
  so.ft_bias_drift_N_per_s = bench.ft_bias_drift_N_per_s;
  so.torque_noise_Nm = bench.torque_noise_Nm;
  so.seed = bench.seed;
  so.ft.seed = bench.seed + 11;
  so.images = bench.images;
  so.image_rate_hz = bench.image_rate_hz;
  so.probe.width_px = bench.image_width;
  so.probe.height_px = bench.image_height;
  so.fault_ft_nonfinite_at_s = bench.fault_ft_nonfinite_at_s;
  so.fault_ft_freeze_at_s = bench.fault_ft_freeze_at_s;
  return so;
}

SimulatedBench::SimulatedBench(const robot::UrdfText& urdf, const sim::SimulatedArmOptions& options) {
  try {
    arm_ = std::make_unique<sim::SimulatedArm>(urdf.text, phantom_, options);
  } catch (const std::invalid_argument& e) {
    throw InputError(urdf.source, e.what());
  }
}

}  // namespace robus::bench
