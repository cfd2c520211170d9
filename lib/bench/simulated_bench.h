#pragma once
// The simulated bench (`--arm sim`): the digital phantom at its placement and the simulated arm
// (a MuJoCo plant with the probe and a wrist F/T) pressing on it. This is where the tools
// compose the simulator with the scan layer, so that lib/scan and lib/control never know
// whether the arm is simulated.
//
// Its settings are the "sim" section of the scan configuration (schemas/scan-config.schema.json
// validates the whole file; the section is read here, not by lib/scan).
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "arm/arm_interface.h"
#include "robot/joint_friction.h"
#include "robot/serial_chain.h"
#include "scan/scan_config.h"
#include "sim/phantom.h"
#include "sim/simulated_arm.h"

namespace robus::bench {

// The "sim" section.
struct SimulatedBenchConfig {
  bool images = true;
  double image_rate_hz = 7.0;
  int image_width = 256, image_height = 256;
  std::uint64_t seed = 1;
  // sim.initial_q_rad: the start posture; the default suits the built-in Panda (another arm needs
  // its own, inside its limits: the simulated arm refuses one outside them).
  arm::Vector7d initial_q = (arm::Vector7d() << 0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785).finished();
  // The plant (sim::SimulatedArmOptions says what each does): sim.joint_friction is a number or
  // a list of 7 (the Coulomb friction loss, N m), sim.friction_model "none", "panda_identified"
  // (Gaz et al.'s identified sigmoid), "sigmoid" (sim.friction_phi1/phi2/phi3) or "stribeck"
  // (sim.coulomb_friction_Nm, static_friction_Nm, stribeck_velocity_rad_per_s,
  // viscous_friction_Nms), each a number or a list of 7.
  double joint_damping = 0.4, payload_error_kg = 0.25, torque_noise_Nm = 0.02;
  robot::JointVector joint_friction = robot::JointVector::Constant(0.15);
  robot::JointFrictionParameters friction;  // (apply_robot_defaults: the Panda's identified one)
  bool friction_given = false;              // sim.friction_model was in the configuration
  int command_latency_cycles = 0;
  double ft_bias_drift_N_per_s = 0.0;
  // Fault injection for tests of the safety stops (negative: never).
  double fault_ft_nonfinite_at_s = -1.0;
  double fault_ft_freeze_at_s = -1.0;
  // sim.fault_phantom_offset_m: the phantom lies this far (robot base frame, m) from where the
  // calibration (phantom_in_base, or the bench's placement) says: a calibration error, a patient
  // who moved before the scan. +z: higher, so the descent to the stand-off runs into the skin;
  // -z: lower, so the approach finds no contact.
  Eigen::Vector3d fault_phantom_offset_m = Eigen::Vector3d::Zero();
};

// The "sim" section of a parsed scan configuration (config.source; `path` names the file in
// an InputError). Absent section: the defaults.
SimulatedBenchConfig read_bench_config(const scan::ScanConfig& config, const std::string& path);
nlohmann::json bench_config_json(const SimulatedBenchConfig& bench);

// Where the bench puts the digital phantom in the robot base frame
// (sim::SimulatedArmOptions::default_phantom_placement).
Eigen::Isometry3d phantom_placement();

// A scan configuration completed for the bench: the phantom's placement as the calibration when
// the configuration gives none.
void apply_bench_calibration(scan::ScanConfig& config);

// The defaults of every layer for the bench: parse_scan_config({}) with the bench calibration.
scan::ScanConfig default_bench_scan_config();

// The scan configuration's effective JSON with the bench's "sim" section (as --print-config
// shows it and the session records it).
nlohmann::json effective_config_json(const scan::ScanConfig& config, const SimulatedBenchConfig& bench);

// What an arm-facing tool (execute-scan, probe-ribs, arm-sim) reads before anything moves: the
// scan configuration of `config_file` (empty: the defaults) with the bench's calibration when it
// gives none, the flange link of `tip_link` when given, and the bench's "sim" section.
struct ToolConfiguration {
  scan::ScanConfig scan;
  SimulatedBenchConfig bench;
};
ToolConfiguration read_tool_configuration(const std::string& config_file, const std::string& tip_link);

// The defaults that depend on the arm, once its URDF is loaded (`robot_name`, its <robot name>),
// for what the configuration left unsaid: on the Panda ("panda") the bench's plant gets Gaz et
// al.'s identified joint friction (sim.friction_model panda_identified: the honest bench); on any
// other arm the plant keeps sim.joint_friction alone and the controller's friction feed-forward
// is none (compensation.friction_model: the Panda's identification fits no other arm), said in
// a log line.
void apply_robot_defaults(ToolConfiguration& config, const std::string& robot_name);

sim::SimulatedArmOptions simulated_arm_options(const scan::ScanConfig& config, const SimulatedBenchConfig& bench);

// The phantom and the arm on it. The arm is built from the URDF text on its own (the controller
// loads its model from the same text, separately).
class SimulatedBench {
 public:
  SimulatedBench(const robot::UrdfText& urdf, const sim::SimulatedArmOptions& options);
  SimulatedBench(const SimulatedBench&) = delete;
  SimulatedBench& operator=(const SimulatedBench&) = delete;
  sim::SimulatedArm& arm() { return *arm_; }
  const sim::Phantom& phantom() const { return phantom_; }

 private:
  sim::Phantom phantom_;
  std::unique_ptr<sim::SimulatedArm> arm_;
};

}  // namespace robus::bench
