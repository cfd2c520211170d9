#pragma once
// Configuration of a robot scan (execute-scan --config C.json; schema:
// schemas/scan-config.schema.json). Every field has a default, so an empty object {} is a
// valid configuration for the Panda and the digital phantom. The "sim" section belongs to the
// simulated bench (lib/bench/bench_config.h): it is validated by the schema here and read there.
#include <Eigen/Geometry>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "control/disturbance_observer.h"
#include "control/unified_controller.h"

namespace robus::scan {

// Limits that make the scan fail safe. Motion and force commands pass through jerk-limited
// generators with these bounds; the checks that stop the arm (exit 3) use the *_stop values.
struct SafetyLimits {
  double force_cap_N = 20.0;                 // the desired force is saturated here
  double force_stop_N = 35.0;                // a sensed force above this stops the scan
  double force_rate_N_per_s = 10.0;          // force command interpolation
  double force_accel_N_per_s2 = 50.0;
  double force_jerk_N_per_s3 = 500.0;
  double max_speed_m_per_s = 0.10;           // task-point motion generator (an expert's transitions)
  double max_accel_m_per_s2 = 0.5;
  double max_jerk_m_per_s3 = 20.0;
  double max_angular_speed_rad_per_s = 0.5;
  double max_angular_accel_rad_per_s2 = 2.0;
  double max_angular_jerk_rad_per_s3 = 40.0;
  double max_joint_speed_rad_per_s = 0.5;    // joint-space move to the start
  double max_joint_accel_rad_per_s2 = 1.0;
  double max_joint_jerk_rad_per_s3 = 5.0;
  double posture_speed_rad_per_s = 0.1;      // null-space posture target generator
  double joint_position_margin_rad = 0.02;   // stop when a joint comes this close to its limit
  double planning_joint_margin_rad = 0.10;   // every path pose must be reachable this far inside
  double joint_velocity_fraction = 0.9;      // stop above this fraction of the URDF velocity limit
  double soft_velocity_fraction = 0.5;       // brake the excess above this fraction ...
  double soft_velocity_damping_Nms = 10.0;   // ... with this viscous gain (N m s/rad)
  double torque_fraction = 0.9;              // saturate torques at this fraction of the URDF effort
  double stale_sensor_s = 0.005;             // F/T or joint state older than this stops the scan
  double image_timeout_s = 1.0;              // once frames came, none for this long stops the scan
  // Workspace of the desired task position, in the phantom frame (m): commands are projected
  // into this box.
  Eigen::Vector3d workspace_min_m{-0.25, -0.05, -0.30};
  Eigen::Vector3d workspace_max_m{0.25, 0.60, 0.30};
};

// Establishing and leaving contact.
struct ContactOptions {
  double clearance_m = 0.08;            // moves to the start pass this high above every reference pose
  double standoff_m = 0.03;             // start this far above the first pose, along the probe axis
  double approach_speed_m_per_s = 0.01; // then descend along the axis at this speed ...
  double contact_threshold_N = 2.0;     // ... until the force along n reaches this
  double max_approach_m = 0.06;         // no contact within this travel: runtime failure
  double settle_force_tolerance_N = 0.5;  // the force ramp is done within this of F_d
  double retract_m = 0.05;              // lift this far at the end
  int ft_bias_samples = 200;            // F/T bias averaged at rest before moving
};

// Replay of an expert session.
struct ReplayOptions {
  int pod_window = 100;            // columns of the POD snapshot matrix
  double contact_on_N = 2.0;       // the expert is in contact above this force ...
  double contact_off_N = 1.0;      // ... and leaves it below this (hysteresis)
  double pose_smoothing_s = 0.04;  // Gaussian smoothing of the tracked pose (tracker noise), s
  double max_normal_deviation_rad = 0.5;  // POD directions farther than this from the probe axis are not used
};

// Tuning numbers of the scan runner: phase time budgets, settle criteria, margins of the run's
// budget and of the reserved recording, and the generators' constants (docs/scan-runner.md).
struct RunnerOptions {
  // Time budgets (s) of the phases that wait for the arm to settle: a phase that does not
  // complete in its budget ends the scan (kPhaseTimeout, a runtime failure), instead of waiting
  // forever on a target the arm cannot reach. The follow is bounded by its reference, the
  // force ramp by its own timeout below.
  double bias_budget_s = 10.0;
  double move_budget_s = 120.0;
  double approach_budget_margin_s = 10.0;  // approach: max_approach_m / approach_speed + this
  double release_budget_s = 15.0;
  double retract_budget_s = 30.0;
  double run_budget_margin_s = 180.0;      // the whole run: the reference's duration + this
  double reserve_margin_s = 60.0;          // recording reserved for the reference's duration + this
  // Completion of the move to the start and of the retraction (task-point distances, m).
  double lift_settle_m = 2e-3;             // the lift is done this close to its target
  double standoff_settle_m = 3e-3;         // the descent is done at rest this close to the stand-off ...
  double standoff_settle_far_m = 5e-3;     // ... or this close after standoff_settle_s at rest
  double standoff_settle_s = 2.0;
  double rest_speed_m_per_s = 5e-3;        // at rest: task-point speed below this
  // The lift or the descent at rest, its generator on target, yet farther from it than the
  // stage completes at, for this long: the arm cannot get there (it sags under a tool the
  // models do not know, or sticks on friction); the scan stops with the likely cause instead of
  // waiting out move_budget_s.
  double stall_detect_s = 3.0;
  double force_ramp_timeout_s = 3.0;       // the ramp ends unsettled after this + F_d / force rate
  // Null-space posture generator (its speed is safety.posture_speed_rad_per_s).
  double posture_accel_rad_per_s2 = 1.0;
  double posture_jerk_rad_per_s3 = 5.0;
  double pose_recenter_rad = 0.05;         // the pose generator's orientation anchor moves along past this
  int brake_min_cycles = 300;              // after a stop, brake at least this many cycles
  int progress_every_cycles = 100;         // the progress callback's period
};

struct ScanConfig {
  // The URDF link that is the flange (empty: the tree's single leaf link).
  std::string tip_link;
  Eigen::Isometry3d tool = default_tool();              // flange -> probe face centre
  // Calibration: the phantom (patient) frame in the robot base frame. A configuration without
  // "phantom_in_base" leaves it to the arm's bench: the simulated bench puts the digital
  // phantom at a known placement (lib/bench); a real arm needs it given.
  Eigen::Isometry3d base_from_phantom = Eigen::Isometry3d::Identity();
  bool calibration_given = false;
  // The ultrasound image calibration: (col * spacing_x, row * spacing_y, 0, 1) -> probe face
  // frame (m), for frames from an outside source (--images igtl://). Absent: the source's own
  // (the simulated probe's for arm-sim).
  std::optional<Eigen::Isometry3d> image_to_probe;
  control::ControllerGains gains = default_gains();
  control::ForceModulation modulation{50.0, 3.0};  // beta 50 /m: 1 mm of lag blends 5 % toward F_d,min
  // "compensation": what the controller adds to the paper's law on a real arm (friction
  // feed-forward, the disturbance observer, a configured tool mass); docs/robot-model.md.
  control::DisturbanceCompensationOptions compensation = default_compensation();
  // Whether the configuration named compensation.friction_model (else the default, the Panda's
  // identified friction, which the bench drops for another arm: bench::apply_robot_defaults).
  bool compensation_friction_given = false;
  SafetyLimits safety;
  ContactOptions contact;
  ReplayOptions replay;
  RunnerOptions runner;
  double record_rate_hz = 1000.0;   // robot streams (the images keep their own rate)
  nlohmann::json source;            // the JSON it came from (recorded into the session)

  // 0.18 m along the flange axis, the probe's z (toward its tail) pointing back at the flange.
  static Eigen::Isometry3d default_tool();
  // Gains tuned on the simulated Panda over the transverse serpentine (stiffer motion gains and
  // more force damping than the library defaults).
  static control::ControllerGains default_gains();
  // The observer and feed-forward on, the feed-forward with the Panda's identified friction.
  static control::DisturbanceCompensationOptions default_compensation();
};

// Parse and validate (schema + meaning). Throws InputError(path, ...) on any problem.
ScanConfig parse_scan_config(const nlohmann::json& doc, const std::string& path);
ScanConfig read_scan_config(const std::string& path);
// The effective configuration, every field written out (schema-valid).
nlohmann::json scan_config_json(const ScanConfig& config);

}  // namespace robus::scan
