// Every safety event kind of the scan runner, each provoked on the real runner (ScanRunner::run,
// not the checks alone) over the transverse excerpt: on the simulated arm with the scan
// configuration tightened until the event happens, or on the simulated arm behind a scripted
// arm that fails the way a driver or a transport can (refusing a command, a NaN or stuck joint
// state, a lost link, a driver that holds the arm, frames that stop). Each test asserts the
// event (kind, value, limit), stop or clamp, the outcome the tool turns into its exit code (a
// safety stop 3, a runtime failure 1, a completed scan 0), that the force on the tissue stayed
// within the stop threshold, the cap plus its stop margin, over the recorded samples and, in
// the simulator's own truth, over every cycle the arm was stepped (after a stop too: braking,
// lifting off), and that the session written up to the stop reads back with its samples and
// the event. docs/scan-runner.md has the table of kinds and tests.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <vector>

#include "bench/simulated_bench.h"
#include "core/errors.h"
#include "io/session.h"
#include "scan/preflight.h"
#include "scan/reference_trajectory.h"
#include "scan/robot_loader.h"
#include "scan/scan_config.h"
#include "scan/scan_runner.h"
#include "sim/phantom.h"
#include "sim/simulated_arm.h"
#include "arm_support.h"
#include "test_support.h"

using namespace robus;
using scan::SafetyEventKind;

namespace {

const std::string kExcerpt = ROBUS_EXAMPLES_DIR "/paths/transverse-excerpt.json";

// What the scripted arm does besides passing the simulated arm through (negative: never).
struct Script {
  bool start_fails = false;             // start() throws (the driver does not hand over control)
  bool link_lost_after_start = false;   // start() succeeds, then every call throws std::runtime_error
  double refuse_commands_at_s = -1.0;   // command() throws SafetyStop (the driver refuses torques)
  double driver_holds_at_s = -1.0;      // wait_cycle() throws SafetyStop (its reflex holds the arm)
  double link_lost_at_s = -1.0;         // every call throws std::runtime_error (a lost connection)
  double nan_joint_state_at_s = -1.0;   // joint_state() reads NaN positions
  double stuck_joint_state_at_s = -1.0; // joint_state() keeps the state of that time (a stuck driver)
};

// The simulated arm as the runner sees it through a driver that fails as scripted; and the
// simulator's truth of every cycle it was stepped: the contact force on the tissue, whether a
// command came after the stop.
class ScriptedArm : public arm::Arm {
 public:
  ScriptedArm(sim::SimulatedArm& inner, const Script& script) : sim_(inner), s_(script) {}
  arm::ArmInfo info() const override { return sim_.info(); }
  double cycle_s() const override { return sim_.cycle_s(); }
  void start() override {
    if (s_.start_fails) throw std::runtime_error("the driver did not hand over control");
    if (s_.link_lost_after_start) lost_ = true;
  }
  arm::JointState joint_state() const override {
    link();
    arm::JointState js = sim_.joint_state();
    if (due(s_.stuck_joint_state_at_s)) {
      if (!stuck_) stuck_ = js;
      js = *stuck_;
    }
    if (due(s_.nan_joint_state_at_s)) js.q[2] = std::numeric_limits<double>::quiet_NaN();
    return js;
  }
  arm::ForceTorque wrench() const override {
    link();
    return sim_.wrench();
  }
  void command(const arm::Vector7d& tau) override {
    link();
    if (due(s_.refuse_commands_at_s)) throw SafetyStop("the driver refused the torque command");
    sim_.command(tau);
    ++commands_;
  }
  bool gravity_compensated() const override { return sim_.gravity_compensated(); }
  void wait_cycle() override {
    link();
    if (due(s_.driver_holds_at_s)) throw SafetyStop("the driver's reflex holds the arm");
    sim_.wait_cycle();
    ++cycles_;
    peak_force_N_ = std::max(peak_force_N_, sim_.contact().force_on_probe.norm());
  }

  long cycles() const { return cycles_; }      // stepped by the runner (the scan, braking, lifting off)
  long commands() const { return commands_; }  // accepted
  double peak_force_N() const { return peak_force_N_; }  // the simulator's truth, every cycle

 private:
  bool due(double at_s) const { return at_s >= 0.0 && sim_.time() >= at_s; }
  void link() const {
    if (lost_ || due(s_.link_lost_at_s)) throw std::runtime_error("connection to the driver lost");
  }
  sim::SimulatedArm& sim_;
  Script s_;
  mutable std::optional<arm::JointState> stuck_;
  bool lost_ = false;
  long cycles_ = 0, commands_ = 0;
  double peak_force_N_ = 0.0;
};

// Frames of a scanner at 10 Hz on the arm's clock (16 x 16, cheap: the simulated probe's B-mode
// is not what is tested), none after `stop_at_s` (the scanner unplugged): latest() keeps
// returning the last one, as a source whose stream stopped does.
class ScriptedImages : public arm::ImageSource {
 public:
  ScriptedImages(const arm::Arm& arm, double stop_at_s) : arm_(arm), stop_at_s_(stop_at_s), pixels_(16 * 16, 128) {}
  arm::UltrasoundStreamInfo stream_info() const override { return {true, kRate, 16, 16}; }
  bool latest(arm::UltrasoundFrame& f) const override {
    const double t = std::min(arm_.joint_state().t, stop_at_s_);
    f.index = static_cast<std::uint64_t>(std::floor(t * kRate));
    f.t = f.index / kRate;
    f.width = f.height = 16;
    f.pixels = pixels_.data();
    f.spacing_x_m = f.spacing_y_m = 2.5e-3;
    return true;
  }

 private:
  static constexpr double kRate = 10.0;
  const arm::Arm& arm_;
  double stop_at_s_;
  std::vector<std::uint8_t> pixels_;
};

// One provoked run: the configuration and the simulated arm's options as a test tightens them.
struct Provocation {
  scan::ScanConfig config = bench::default_bench_scan_config();
  double reference_cap_N = 20.0;   // the reference's forces are read (saturated) at this cap
  // The simulated bench as execute-scan builds it (bench::simulated_arm_options), with its
  // faults: sim.fault_ft_freeze_at_s, fault_ft_nonfinite_at_s, fault_phantom_offset_m.
  bench::SimulatedBenchConfig sim;
  Script script;
  bool images = false;
  double images_stop_at_s = 1e9;
  Provocation() {
    config.record_rate_hz = 200.0;  // the sessions stay small; 5 ms between samples
    sim.images = false;
  }
};

struct Outcome {
  scan::ScanResult result;
  scan::SafetyLimits limits;
  double record_period_s = 0.0;
  io::Session read_back;               // the session as written to disk and read again
  double peak_recorded_force_N = 0.0;  // the largest sensed force over the recorded samples
  double peak_true_force_N = 0.0;      // the simulator's, over every cycle the arm was stepped
  double final_true_force_N = 0.0;     // the simulator's, when the runner returned
  long cycles_after_stop = 0;          // stepped after the loop ended: braking, lifting off
  long commands_after_stop = 0;        // accepted after the loop ended
  double final_speed_rad_per_s = 0.0;  // |dq| of the simulated arm when the runner returned
};

Outcome provoke(const Provocation& s, const std::string& name) {
  static const sim::Phantom phantom;
  const control::RobotModel model = scan::load_robot_model("", s.config);
  const auto ref = scan::read_path_reference(kExcerpt, s.reference_cap_N);
  sim::SimulatedArm sim_arm(test::panda_urdf(), phantom,
                            test::with_probe_of(bench::simulated_arm_options(s.config, s.sim), model));
  ScriptedArm arm(sim_arm, s.script);
  ScriptedImages images(arm, s.images_stop_at_s);
  const auto pre = scan::preflight(model, ref, s.config, arm.joint_state().q);
  scan::ScanRunner runner(model, s.config, ref, pre);
  Outcome r;
  r.result = runner.run(arm, s.images ? &images : nullptr);
  r.limits = s.config.safety;
  r.record_period_s = 1.0 / s.config.record_rate_hz;
  r.peak_true_force_N = arm.peak_force_N();
  r.final_true_force_N = sim_arm.contact().force_on_probe.norm();
  // The loop steps and commands the arm once per cycle (the stopping cycle commands nothing).
  r.cycles_after_stop = arm.cycles() - static_cast<long>(r.result.cycles);
  r.commands_after_stop = arm.commands() - static_cast<long>(r.result.cycles);
  r.final_speed_rad_per_s = sim_arm.joint_state().dq.norm();
  if (r.result.session.wrench)
    for (const auto& f : r.result.session.wrench->force) r.peak_recorded_force_N = std::max(r.peak_recorded_force_N, f.norm());
  const std::string path = (test::scratch_dir("scan_safety_stops") / (name + ".h5")).string();
  io::write_session(path, r.result.session, true);
  io::SessionRequirements req;
  req.probe_pose = req.wrench = req.joint_state = req.commands = true;
  req.ultrasound = s.images;
  r.read_back = io::read_session(path, req);
  const scan::SafetyEvent* last = r.result.events.empty() ? nullptr : &r.result.events.back();
  std::printf("%s: %s %s at %.3f s (value %.4g, limit %.4g); peak force recorded %.2f N, true %.2f N, at the end "
              "%.2f N (cap %.1f, stop %.1f); %ld cycles (%.0f ms) after the stop to %.3f rad/s, lifted %.1f mm; "
              "read back: %zu poses, %zu wrenches to %.3f s\n",
              name.c_str(), r.result.completed ? "completed," : (r.result.safety_stop ? "safety stop," : "failure,"),
              last ? scan::to_string(last->kind) : "no event", last ? last->t_s : 0.0, last ? last->value : 0.0,
              last ? last->limit : 0.0, r.peak_recorded_force_N, r.peak_true_force_N, r.final_true_force_N,
              r.limits.force_cap_N, r.limits.force_stop_N, r.cycles_after_stop,
              1e3 * static_cast<double>(r.cycles_after_stop) * sim_arm.cycle_s(), r.final_speed_rad_per_s,
              1e3 * r.result.retracted_m, r.read_back.probe_pose ? r.read_back.probe_pose->size() : std::size_t{0},
              r.read_back.wrench ? r.read_back.wrench->t.size() : std::size_t{0},
              r.read_back.wrench && !r.read_back.wrench->t.empty() ? r.read_back.wrench->t.back() : 0.0);
  return r;
}

const scan::SafetyEvent* find_event(const scan::ScanResult& r, SafetyEventKind kind) {
  for (const auto& e : r.events)
    if (e.kind == kind) return &e;
  return nullptr;
}

// What execute-scan exits with for this result (tools/execute-scan.cpp: a safety stop throws
// SafetyStop, exit 3; any other end before done RuntimeFailure, exit 1). tests/cli/execute_scan.sh
// checks the tool itself for a few of the kinds.
int exit_code(const scan::ScanResult& r) { return r.safety_stop ? 3 : (r.completed ? 0 : 1); }

// Braking after a stop takes a few cycles: the force on the tissue may pass the stop threshold
// by what it rises in them (at the descent's 0.1 m/s into the skin about 0.4 N).
constexpr double kBrakingOvershootN = 1.0;

// The force on the tissue stayed within the cap plus its stop margin (the stop threshold):
// every recorded sample, and the simulator's truth of every cycle but for the braking overshoot.
void expect_force_within_the_stop_threshold(const Outcome& o) {
  const double bound = o.limits.force_cap_N + (o.limits.force_stop_N - o.limits.force_cap_N);
  EXPECT_LE(o.peak_recorded_force_N, bound);
  EXPECT_LE(o.peak_true_force_N, bound + kBrakingOvershootN);
}

// The session on disk: everything recorded up to the end, the events, the outcome.
void expect_session_reads_back(const Outcome& o) {
  const io::Session& mem = o.result.session;
  const io::Session& disk = o.read_back;
  ASSERT_TRUE(disk.probe_pose && disk.wrench && disk.joint_state && disk.commands);
  EXPECT_EQ(io::validate(disk), "");
  ASSERT_GT(disk.probe_pose->size(), 0u);
  EXPECT_EQ(disk.probe_pose->size(), mem.probe_pose->size());
  EXPECT_EQ(disk.wrench->size(), mem.wrench->size());
  EXPECT_EQ(disk.joint_state->size(), mem.joint_state->size());
  EXPECT_EQ(disk.commands->size(), mem.commands->size());
  EXPECT_EQ(disk.probe_pose->t.back(), mem.probe_pose->t.back());
  EXPECT_EQ(disk.wrench->force.back(), mem.wrench->force.back());
  ASSERT_TRUE(disk.metadata.count("safety_events") && disk.metadata.count("scan"));
  const nlohmann::json& events = disk.metadata.at("safety_events");
  ASSERT_EQ(events.size(), o.result.events.size());
  for (std::size_t i = 0; i < events.size(); ++i) {
    const scan::SafetyEvent& e = o.result.events[i];
    EXPECT_EQ(events[i].at("kind").get<std::string>(), scan::to_string(e.kind));
    EXPECT_EQ(events[i].at("stop").get<bool>(), e.stop);
    EXPECT_EQ(events[i].at("count").get<int>(), e.count);
    EXPECT_DOUBLE_EQ(events[i].at("value").get<double>(), e.value);
    EXPECT_DOUBLE_EQ(events[i].at("limit").get<double>(), e.limit);
  }
  const nlohmann::json& scan_meta = disk.metadata.at("scan");
  EXPECT_EQ(scan_meta.at("completed").get<bool>(), o.result.completed);
  EXPECT_EQ(scan_meta.at("safety_stop").get<bool>(), o.result.safety_stop);
  EXPECT_EQ(scan_meta.at("stop_reason").get<std::string>(), o.result.stop_reason);
}

// A stop of this kind ended the scan: it is the last event, the recording runs up to it (within
// a record period), and the session reads back.
const scan::SafetyEvent& expect_stop(const Outcome& o, SafetyEventKind kind, int expected_exit) {
  EXPECT_FALSE(o.result.completed);
  EXPECT_EQ(exit_code(o.result), expected_exit) << o.result.stop_reason;
  static const scan::SafetyEvent none;
  if (o.result.events.empty()) {
    ADD_FAILURE() << "no event for the stop: " << o.result.stop_reason;
    return none;
  }
  const scan::SafetyEvent& e = o.result.events.back();
  EXPECT_EQ(e.kind, kind) << scan::to_string(e.kind) << ": " << o.result.stop_reason;
  EXPECT_TRUE(e.stop);
  for (std::size_t i = 0; i + 1 < o.result.events.size(); ++i) EXPECT_FALSE(o.result.events[i].stop);
  if (o.result.session.probe_pose && !o.result.session.probe_pose->t.empty()) {
    const double last_t = o.result.session.probe_pose->t.back();
    EXPECT_LE(last_t, e.t_s + 1e-9);
    EXPECT_GE(last_t, e.t_s - o.record_period_s - 2e-3);
  }
  expect_session_reads_back(o);
  expect_force_within_the_stop_threshold(o);
  return e;
}

// A clamp of this kind shaped the commands and the scan went on to the end.
const scan::SafetyEvent& expect_clamp(const Outcome& o, SafetyEventKind kind) {
  EXPECT_TRUE(o.result.completed) << o.result.stop_reason;
  EXPECT_EQ(exit_code(o.result), 0);
  for (const auto& e : o.result.events) EXPECT_FALSE(e.stop) << scan::to_string(e.kind);
  expect_session_reads_back(o);
  expect_force_within_the_stop_threshold(o);
  static const scan::SafetyEvent none;
  const scan::SafetyEvent* e = find_event(o.result, kind);
  if (!e) {
    ADD_FAILURE() << "no " << scan::to_string(kind) << " event";
    return none;
  }
  EXPECT_FALSE(e->stop);
  return *e;
}

// After a stop the arm was braked to rest (the joint state could be trusted).
void expect_braked(const Outcome& o, int brake_min_cycles = 300) {
  EXPECT_GE(o.cycles_after_stop, brake_min_cycles);
  EXPECT_LT(o.final_speed_rad_per_s, 0.05);
}

// After a stop in contact the probe was lifted off the skin (contact.retract_m = 50 mm).
void expect_lifted_off(const Outcome& o) {
  EXPECT_GT(o.result.retracted_m, 0.04);
  EXPECT_LT(o.final_true_force_N, 0.5);
}

// After a stop on a joint state that cannot be trusted the arm got no further command: the
// runner neither braked nor lifted on it.
void expect_not_driven_after_the_stop(const Outcome& o) {
  EXPECT_EQ(o.cycles_after_stop, 0);
  EXPECT_EQ(o.commands_after_stop, 0);
  EXPECT_EQ(o.result.retracted_m, 0.0);
}

// The transverse excerpt's timeline on the simulated arm with the defaults: bias from 0, move
// from 0.2 s, approach from 4.9 s, force ramp from 7.8 s, follow 9.4 - 13.4 s, done at 15.7 s.
// Faults scripted at 11 s strike in the middle of the follow, in contact at 15 N.
constexpr double kInFollowS = 11.0;

}  // namespace

// --- clamps: the commands shaped, the scan goes on ------------------------------------------

// The workspace box's floor 4 mm below the excerpt's lowest pose: the approach's target, 60 mm
// below the first pose, is projected up into the box; contact comes above the floor, so the
// scan completes, and no commanded position ever left the box.
TEST(ScanSafetyStops, WorkspaceProjectionKeepsTheApproachTargetInTheBox) {
  Provocation s;
  s.config.safety.workspace_min_m.y() = 0.15;
  const Outcome o = provoke(s, "workspace");
  const scan::SafetyEvent& e = expect_clamp(o, SafetyEventKind::kWorkspaceProjection);
  EXPECT_NEAR(e.t_s, o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kApproach)], 2e-3);
  EXPECT_NEAR(e.value, 0.047, 0.003);  // m, the target moved into the box
  EXPECT_GT(e.count, 1000);            // every cycle of the approach
  const Eigen::MatrixXd& desired = o.read_back.commands->channels.at("desired_position");
  EXPECT_GE(desired.col(1).minCoeff(), 0.15 - 1e-9);
  EXPECT_GT(o.peak_true_force_N, 14.0);  // the scan itself at its 15 N
}

// The reference asks 15 N, the cap is 10 N: every force command is saturated at 10 N and the
// tissue feels about 10 N, not 15.
TEST(ScanSafetyStops, ForceCommandIsSaturatedAtTheCap) {
  Provocation s;
  s.config.safety.force_cap_N = 10.0;
  const Outcome o = provoke(s, "force-cap");
  const scan::SafetyEvent& e = expect_clamp(o, SafetyEventKind::kForceCommandSaturated);
  EXPECT_DOUBLE_EQ(e.value, 15.0);
  EXPECT_DOUBLE_EQ(e.limit, 10.0);
  EXPECT_GT(e.count, 3000);  // the ramp and the 4 s follow
  const Eigen::MatrixXd& desired = o.read_back.commands->channels.at("desired_force");
  EXPECT_LE(desired.rowwise().norm().maxCoeff(), 10.0 + 1e-9);
  EXPECT_LT(o.peak_true_force_N, 11.0);
  EXPECT_GT(o.peak_true_force_N, 9.5);
}

// Torques saturated at a tenth of the URDF effort (8.7 N m on joints 1-4, 1.2 N m on 5-7): the
// wrist's joint 6, which presses the probe, is held at its cap for thousands of cycles; no
// command sent ever exceeds a cap, and the scan still completes.
TEST(ScanSafetyStops, TorqueIsSaturatedAtItsFractionOfTheEffort) {
  Provocation s;
  s.config.safety.torque_fraction = 0.1;
  const Outcome o = provoke(s, "torque");
  const scan::SafetyEvent& e = expect_clamp(o, SafetyEventKind::kTorqueSaturated);
  EXPECT_EQ(e.index, 5);
  EXPECT_NEAR(e.limit, 1.2, 1e-9);
  EXPECT_GE(std::abs(e.value), e.limit);
  EXPECT_GT(e.count, 1000);
  const Eigen::MatrixXd& tau = o.read_back.commands->channels.at("torque");
  for (int j = 0; j < 7; ++j) EXPECT_LE(tau.col(j).cwiseAbs().maxCoeff(), (j < 4 ? 8.7 : 1.2) + 1e-9) << "joint " << j + 1;
}

// --- stops on the sensed force and the joints ----------------------------------------------

// The phantom is 70 mm higher than the calibration says: the free-space descent to the
// stand-off runs into the skin until the sensed force passes the 35 N stop. The arm brakes and,
// as after any force stop, lifts the probe off (a stop in the move is in contact too).
TEST(ScanSafetyStops, ForceStopOnAPhantomHigherThanCalibratedLiftsTheProbeOff) {
  Provocation s;
  s.sim.fault_phantom_offset_m.z() = 0.07;
  const Outcome o = provoke(s, "force-stop-move");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kForceStop, 3);
  EXPECT_GT(e.value, 35.0);
  EXPECT_LT(e.value, 35.5);
  EXPECT_DOUBLE_EQ(e.limit, 35.0);
  EXPECT_EQ(o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kApproach)], -1.0);  // in the move
  expect_braked(o);
  expect_lifted_off(o);
}

// A stop threshold 0.1 N above the 15 N cap (and command): the follow's force ripple under the
// paper's law alone (the disturbance observer, which smooths it, off) passes it.
TEST(ScanSafetyStops, ForceStopInTheFollowBrakesAndLiftsOff) {
  Provocation s;
  s.config.compensation.disturbance_observer = false;
  s.config.compensation.friction_compensation = false;
  s.config.safety.force_cap_N = 15.0;
  s.config.safety.force_stop_N = 15.1;
  const Outcome o = provoke(s, "force-stop-follow");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kForceStop, 3);
  EXPECT_GT(e.value, 15.1);
  EXPECT_LT(e.value, 15.3);
  EXPECT_GT(e.t_s, o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kForceRamp)]);
  expect_braked(o);
  expect_lifted_off(o);
}

// A 0.8 rad margin (planned with it too): the path passes the preflight, but lifting off at the
// end winds joint 4 toward its lower limit (-3.07 rad) into the margin.
TEST(ScanSafetyStops, JointPositionStopInTheRetraction) {
  Provocation s;
  s.config.safety.joint_position_margin_rad = 0.8;
  s.config.safety.planning_joint_margin_rad = 0.8;
  const Outcome o = provoke(s, "joint-position");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kJointPositionStop, 3);
  EXPECT_EQ(e.index, 3);
  EXPECT_NEAR(e.limit, -3.0718 + 0.8, 1e-3);
  EXPECT_LT(e.value, e.limit);
  EXPECT_GT(e.value, e.limit - 1e-3);  // caught the cycle it crossed
  EXPECT_GT(e.t_s, o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kRetract)]);
  expect_braked(o);
  EXPECT_EQ(o.result.retracted_m, 0.0);  // a joint-limit stop moves nothing more
}

// The stop at a fifth of the URDF velocity limits (0.435 rad/s on joints 1-4; the soft limit at
// a tenth): the joint-space move to the start, at up to 0.5 rad/s, passes it on joint 2.
TEST(ScanSafetyStops, JointVelocityStopInTheMoveToTheStart) {
  Provocation s;
  s.config.safety.joint_velocity_fraction = 0.2;
  s.config.safety.soft_velocity_fraction = 0.1;
  const Outcome o = provoke(s, "joint-velocity");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kJointVelocityStop, 3);
  EXPECT_EQ(e.index, 1);
  EXPECT_NEAR(e.limit, 0.2 * 2.175, 1e-9);
  EXPECT_GT(std::abs(e.value), e.limit);
  EXPECT_LT(std::abs(e.value), e.limit + 0.01);
  EXPECT_EQ(o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kApproach)], -1.0);
  expect_braked(o);
}

// --- stops on the sensors ----------------------------------------------------------------------

// The F/T freezes in the follow: stale after stale_sensor_s (5 ms); the joint state is fine, so
// the arm brakes and lifts off.
TEST(ScanSafetyStops, StaleForceSensorBrakesAndLiftsOff) {
  Provocation s;
  s.sim.fault_ft_freeze_at_s = kInFollowS;
  const Outcome o = provoke(s, "stale-ft");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kStaleSensor, 3);
  EXPECT_NEAR(e.t_s, kInFollowS + 0.005, 1.5e-3);
  EXPECT_GT(e.value, 0.005);
  EXPECT_DOUBLE_EQ(e.limit, 0.005);
  expect_braked(o);
  expect_lifted_off(o);
}

// The driver's joint state stops advancing (its time and positions stuck): stopped on the next
// cycle, and nothing is braked or lifted on velocities that cannot be believed.
TEST(ScanSafetyStops, StuckJointStateStopsWithoutDrivingTheArm) {
  Provocation s;
  s.script.stuck_joint_state_at_s = kInFollowS;
  const Outcome o = provoke(s, "stuck-joints");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kStaleSensor, 3);
  EXPECT_NEAR(e.t_s, kInFollowS, 1.5e-3);
  expect_not_driven_after_the_stop(o);
}

// The F/T reads NaN in the follow: stopped that cycle, braked and lifted off.
TEST(ScanSafetyStops, NonFiniteForceSensorBrakesAndLiftsOff) {
  Provocation s;
  s.sim.fault_ft_nonfinite_at_s = kInFollowS;
  const Outcome o = provoke(s, "nan-ft");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kNonFiniteSensor, 3);
  EXPECT_NEAR(e.t_s, kInFollowS, 1.5e-3);
  expect_braked(o);
  expect_lifted_off(o);
}

// A joint position reads NaN: stopped that cycle, the arm not driven on it.
TEST(ScanSafetyStops, NonFiniteJointStateStopsWithoutDrivingTheArm) {
  Provocation s;
  s.script.nan_joint_state_at_s = kInFollowS;
  const Outcome o = provoke(s, "nan-joints");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kNonFiniteSensor, 3);
  EXPECT_NEAR(e.t_s, kInFollowS, 1.5e-3);
  expect_not_driven_after_the_stop(o);
}

// The scanner's frames stop in the follow: a second without one (image_timeout_s) is a stop;
// the arm is fine, so it brakes and lifts off. The frames up to the loss are in the session.
TEST(ScanSafetyStops, ImageLossBrakesAndLiftsOff) {
  Provocation s;
  s.images = true;
  s.images_stop_at_s = 10.0;
  const Outcome o = provoke(s, "image-loss");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kImageLoss, 3);
  EXPECT_NEAR(e.t_s, 11.0, 2e-3);
  EXPECT_GT(e.value, 1.0);
  EXPECT_DOUBLE_EQ(e.limit, 1.0);
  expect_braked(o);
  expect_lifted_off(o);
  ASSERT_TRUE(o.read_back.ultrasound);
  EXPECT_EQ(o.read_back.ultrasound->size(), o.result.images);
  EXPECT_EQ(o.result.images, 101u);  // 10 Hz, frames 0 .. 100 (t 0 .. 10.0 s)
  EXPECT_DOUBLE_EQ(o.read_back.ultrasound->t.back(), 10.0);
}

// --- stops from the arm ------------------------------------------------------------------------

// The driver refuses a torque command (SafetyStop from command()): a safety stop where it
// happened; the brake's commands are refused as well, the arm is left to its driver.
TEST(ScanSafetyStops, CommandRefusedByTheDriver) {
  Provocation s;
  s.script.refuse_commands_at_s = kInFollowS;
  const Outcome o = provoke(s, "command-refused");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kCommandRefused, 3);
  EXPECT_NEAR(e.t_s, kInFollowS, 1.5e-3);
  EXPECT_EQ(o.commands_after_stop, 0);
}

// The driver's reflex holds the arm (SafetyStop from wait_cycle()).
TEST(ScanSafetyStops, ArmStopWhenTheDriverHoldsTheArm) {
  Provocation s;
  s.script.driver_holds_at_s = kInFollowS;
  const Outcome o = provoke(s, "arm-stop");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kArmStop, 3);
  EXPECT_NEAR(e.t_s, kInFollowS, 1.5e-3);
  EXPECT_EQ(o.cycles_after_stop, 0);  // every further cycle is refused too
  EXPECT_EQ(o.result.retracted_m, 0.0);
}

// The link to the driver is lost in the follow (std::runtime_error from every call).
TEST(ScanSafetyStops, ArmFailureWhenTheLinkIsLost) {
  Provocation s;
  s.script.link_lost_at_s = kInFollowS;
  const Outcome o = provoke(s, "link-lost");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kArmFailure, 3);
  EXPECT_NEAR(e.t_s, kInFollowS, 1.5e-3);
  EXPECT_NE(o.result.stop_reason.find("connection to the driver lost"), std::string::npos);
  expect_not_driven_after_the_stop(o);
}

// The driver does not hand over control: a safety stop before the first cycle, and an arm that
// was never taken over is not commanded at all (no braking either).
TEST(ScanSafetyStops, ArmFailureAtTheStartCommandsNothing) {
  Provocation s;
  s.script.start_fails = true;
  const Outcome o = provoke(s, "start-fails");
  EXPECT_FALSE(o.result.completed);
  EXPECT_EQ(exit_code(o.result), 3);
  ASSERT_EQ(o.result.events.size(), 1u);
  EXPECT_EQ(o.result.events[0].kind, SafetyEventKind::kArmFailure);
  EXPECT_TRUE(o.result.events[0].stop);
  EXPECT_EQ(o.result.cycles, 0u);
  expect_not_driven_after_the_stop(o);
  EXPECT_EQ(o.read_back.probe_pose->size(), 0u);
  ASSERT_TRUE(o.read_back.metadata.count("safety_events"));
  EXPECT_EQ(o.read_back.metadata.at("safety_events").at(0).at("kind"), "arm_failure");
  for (double t : o.result.phase_start_s) EXPECT_EQ(t, -1.0);  // no phase ever started
}

// The link is lost right after the start, before the first cycle: a safety stop with its event,
// not an exception out of the runner, and a session (empty) that reads back.
TEST(ScanSafetyStops, ArmFailureBeforeTheFirstCycleIsAStopNotAThrow) {
  Provocation s;
  s.script.link_lost_after_start = true;
  Outcome o;
  ASSERT_NO_THROW(o = provoke(s, "link-lost-at-start"));
  EXPECT_FALSE(o.result.completed);
  EXPECT_EQ(exit_code(o.result), 3);
  ASSERT_EQ(o.result.events.size(), 1u);
  EXPECT_EQ(o.result.events[0].kind, SafetyEventKind::kArmFailure);
  EXPECT_NE(o.result.stop_reason.find("connection to the driver lost"), std::string::npos);
  expect_not_driven_after_the_stop(o);
  EXPECT_EQ(o.read_back.probe_pose->size(), 0u);
  EXPECT_EQ(o.read_back.metadata.at("safety_events").at(0).at("kind"), "arm_failure");
  EXPECT_EQ(o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kBias)], -1.0);
}

// --- runtime failures: the scan cannot go on, the arm is fine ----------------------------------

// The phantom is 100 mm lower than calibrated: the approach travels its 60 mm without reaching
// the 2 N contact threshold. A runtime failure (exit 1), braked, nothing touched.
TEST(ScanSafetyStops, NoContactOnAPhantomLowerThanCalibrated) {
  Provocation s;
  s.sim.fault_phantom_offset_m.z() = -0.10;
  const Outcome o = provoke(s, "no-contact");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kNoContact, 1);
  EXPECT_DOUBLE_EQ(e.value, 0.06);
  EXPECT_DOUBLE_EQ(e.limit, 2.0);
  EXPECT_GT(e.t_s, o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kApproach)] + 6.0);  // 60 mm at 10 mm/s
  EXPECT_LT(o.peak_true_force_N, 1e-9);
  expect_braked(o);
}

// A 2 s budget for the move to the start, which takes 4.7 s: a phase timeout (exit 1) 2 s after
// the move began.
TEST(ScanSafetyStops, PhaseTimeoutOfTheMoveToTheStart) {
  Provocation s;
  s.config.runner.move_budget_s = 2.0;
  const Outcome o = provoke(s, "phase-timeout");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kPhaseTimeout, 1);
  EXPECT_EQ(e.index, static_cast<int>(scan::ScanPhase::kMoveToStart));
  EXPECT_DOUBLE_EQ(e.limit, 2.0);
  EXPECT_NEAR(e.t_s, o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kMoveToStart)] + 2.0, 1.5e-3);
  expect_braked(o);
}

// The whole run's budget: the reference's 4 s with no margin ends the scan in the move (which
// alone takes 4.7 s), noted as the move's timeout against the run's budget.
TEST(ScanSafetyStops, PhaseTimeoutOfTheWholeRun) {
  Provocation s;
  s.config.runner.run_budget_margin_s = 0.0;
  const Outcome o = provoke(s, "run-budget");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kPhaseTimeout, 1);
  EXPECT_EQ(e.index, static_cast<int>(scan::ScanPhase::kMoveToStart));
  EXPECT_NEAR(e.limit, 3.9916, 1e-3);  // the reference's duration
  EXPECT_GT(e.value, e.limit);
  EXPECT_LT(e.value, e.limit + 1.5e-3);
  EXPECT_NE(o.result.stop_reason.find("did not finish within"), std::string::npos) << o.result.stop_reason;
  expect_braked(o);
}

// A 1 kg tool the arm's models do not carry, with every compensation off (the paper's law
// alone): the lift rests 3-4 mm below its target. The move says so within seconds, naming the
// likely cause, instead of waiting out its 120 s budget (a runtime failure, exit 1).
TEST(ScanSafetyStops, MoveThatCannotConvergeSaysTheArmSagsWithinSeconds) {
  Provocation s;
  s.sim.payload_error_kg = 1.0;
  s.config.compensation.disturbance_observer = false;
  s.config.compensation.friction_compensation = false;
  const Outcome o = provoke(s, "move-sags");
  const scan::SafetyEvent& e = expect_stop(o, SafetyEventKind::kPhaseTimeout, 1);
  EXPECT_EQ(e.index, static_cast<int>(scan::ScanPhase::kMoveToStart));
  const double move_t0 = o.result.phase_start_s[static_cast<int>(scan::ScanPhase::kMoveToStart)];
  EXPECT_LT(e.t_s - move_t0, 10.0);
  EXPECT_GT(e.value, 2e-3);  // mm off its target, more than the lift completes at
  std::printf("%s\n", o.result.stop_reason.c_str());
  EXPECT_NE(o.result.stop_reason.find("sags"), std::string::npos) << o.result.stop_reason;
  EXPECT_NE(o.result.stop_reason.find("tool mass"), std::string::npos) << o.result.stop_reason;
  expect_braked(o);
}

// The same tool with the compensation on (the default): the move converges and the scan of
// the excerpt completes with the sensed force within 1 N of the cap.
TEST(ScanSafetyStops, TheDisturbanceObserverCarriesAnUnknownToolToTheEnd) {
  Provocation s;
  s.sim.payload_error_kg = 1.0;
  const Outcome o = provoke(s, "unknown-tool");
  EXPECT_TRUE(o.result.completed) << o.result.stop_reason;
  EXPECT_LE(o.peak_true_force_N, o.limits.force_cap_N + 1.0);
}
