// The scan cycle's safety pieces without an arm: the command shaping (workspace projection,
// force cap and interpolation, soft joint-velocity limit, torque saturation), the sensor checks
// and the phase machine's bias phase and time budget.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "bench/simulated_bench.h"
#include "scan/command_shaping.h"
#include "scan/robot_loader.h"
#include "scan/scan_phases.h"
#include "scan/sensor_checks.h"

using namespace robus;
using control::Vector7d;
using Eigen::Vector3d;

namespace {

// Caps by hand (no URDF): every joint 10 N m, 1 rad/s, within +-2 rad.
scan::JointCaps unit_caps() {
  scan::JointCaps c;
  c.torque = Vector7d::Constant(10.0);
  c.velocity = Vector7d::Constant(1.0);
  c.lower = Vector7d::Constant(-2.0);
  c.upper = Vector7d::Constant(2.0);
  return c;
}

}  // namespace

TEST(ScanCommandShaping, ATargetOutsideTheWorkspaceIsProjectedAndReported) {
  const scan::SafetyLimits lim;  // x in [-0.25, 0.25], y in [-0.05, 0.60], z in [-0.30, 0.30]
  const auto inside = scan::project_into_workspace(Vector3d(0.1, 0.2, -0.1), lim, 1.0);
  EXPECT_EQ(inside.position_ph, Vector3d(0.1, 0.2, -0.1));
  EXPECT_TRUE(inside.events.empty());

  const auto out = scan::project_into_workspace(Vector3d(0.40, -0.10, 0.0), lim, 2.5);
  EXPECT_EQ(out.position_ph, Vector3d(0.25, -0.05, 0.0));
  ASSERT_EQ(out.events.size(), 1);
  EXPECT_EQ(out.events[0].kind, scan::SafetyEventKind::kWorkspaceProjection);
  EXPECT_FALSE(out.events[0].stop);
  EXPECT_DOUBLE_EQ(out.events[0].t_s, 2.5);
  EXPECT_NEAR(out.events[0].value, std::hypot(0.15, 0.05), 1e-12);  // the distance moved
}

TEST(ScanCommandShaping, AForceAboveTheCapIsSaturatedAtExactlyTheCap) {
  const scan::SafetyLimits lim;  // cap 20 N, 10 N/s
  control::JerkLimitedFilter<1> filter(1e-3);
  using V = control::JerkLimitedFilter<1>::Vector;
  filter.set_limits(V::Constant(lim.force_rate_N_per_s), V::Constant(lim.force_accel_N_per_s2),
                   V::Constant(lim.force_jerk_N_per_s3));
  filter.reset(V::Constant(19.0));
  auto f = scan::shape_force_command(30.0, filter, lim, 0.5);
  ASSERT_EQ(f.events.size(), 1);
  EXPECT_EQ(f.events[0].kind, scan::SafetyEventKind::kForceCommandSaturated);
  EXPECT_EQ(f.events[0].value, 30.0);
  EXPECT_EQ(f.events[0].limit, 20.0);
  // Interpolated: one cycle moves the command only a little toward the cap.
  EXPECT_GT(f.goal_N, 19.0);
  EXPECT_LT(f.goal_N, 19.01);
  for (int k = 0; k < 5000; ++k) f = scan::shape_force_command(30.0, filter, lim, 0.5);
  EXPECT_EQ(f.goal_N, 20.0);  // exactly the cap, never past it
  // A filter that starts above the cap (a touch-down at a high sensed force) is capped too.
  filter.reset(V::Constant(25.0));
  EXPECT_EQ(scan::shape_force_command(5.0, filter, lim, 0.6).goal_N, 20.0);
  EXPECT_TRUE(scan::shape_force_command(5.0, filter, lim, 0.6).events.empty());
}

TEST(ScanCommandShaping, ATorqueAboveItsFractionOfTheEffortIsClamped) {
  const scan::ScanConfig config;  // torque_fraction 0.9
  const auto model = scan::load_robot_model("", config);
  const scan::JointCaps caps = scan::joint_caps(model, config.safety);
  for (int i = 0; i < 7; ++i)
    EXPECT_EQ(caps.torque[i], config.safety.torque_fraction * model.joint_limits()[i].effort) << i;
  Vector7d tau = Vector7d::Zero();
  tau[1] = 100.0;    // joint 2, effort 87 N m
  tau[5] = -20.0;    // joint 6, effort 12 N m
  tau[6] = 0.5;
  const auto r = scan::saturate_torque(tau, caps, 3.0);
  EXPECT_EQ(r.torque[1], 0.9 * 87.0);
  EXPECT_EQ(r.torque[5], -0.9 * 12.0);
  EXPECT_EQ(r.torque[6], 0.5);
  ASSERT_EQ(r.events.size(), 2);
  EXPECT_EQ(r.events[0].kind, scan::SafetyEventKind::kTorqueSaturated);
  EXPECT_EQ(r.events[0].index, 1);
  EXPECT_EQ(r.events[0].value, 100.0);
  EXPECT_EQ(r.events[1].index, 5);
  EXPECT_EQ(r.events[1].limit, 0.9 * 12.0);
}

TEST(ScanCommandShaping, TheSoftVelocityLimitBrakesTheExcessWithItsDamping) {
  scan::SafetyLimits lim;  // soft at 0.5 of the URDF limit, 10 N m s/rad, hard stop at 0.9
  const scan::JointCaps caps = unit_caps();  // hard cap 1 rad/s: URDF limit 1 / 0.9, soft 0.5 / 0.9
  const double soft = lim.soft_velocity_fraction * 1.0 / lim.joint_velocity_fraction;
  Vector7d dq = Vector7d::Zero();
  dq[0] = soft + 0.1;     // above the soft limit
  dq[2] = -(soft + 0.2);  // above, moving the other way
  dq[4] = 0.9 * soft;     // below: untouched
  Vector7d tau = Vector7d::Constant(1.0);
  scan::soft_velocity_limit(tau, dq, caps, lim);
  EXPECT_NEAR(tau[0], 1.0 - lim.soft_velocity_damping_Nms * 0.1, 1e-12);
  EXPECT_NEAR(tau[2], 1.0 + lim.soft_velocity_damping_Nms * 0.2, 1e-12);
  EXPECT_EQ(tau[4], 1.0);
  EXPECT_EQ(tau[1], 1.0);
  // shape_torque is the soft limit then the saturation: a large excess ends at the cap.
  dq[0] = 0.99;
  const auto r = scan::shape_torque(Vector7d::Zero(), dq * 1e3, caps, lim, 0.0);
  EXPECT_EQ(r.torque[0], -10.0);
  EXPECT_EQ(r.torque[2], 10.0);
  EXPECT_EQ(r.events.size(), 3);  // joints 1, 3, 5
}

TEST(ScanSensorChecks, EachCheckStopsWithItsEventAndSaysWhetherToBrake) {
  const scan::SafetyLimits lim;  // stale after 5 ms
  const scan::JointCaps caps = unit_caps();
  arm::JointState js;
  js.t = 1.0;
  arm::ForceTorque ft;
  ft.t = 1.0;
  ft.valid = true;
  EXPECT_TRUE(scan::check_sensors(js, ft, 0.999, caps, lim).ok);

  auto bad = js;
  bad.dq[3] = std::numeric_limits<double>::quiet_NaN();
  auto r = scan::check_sensors(bad, ft, 0.999, caps, lim);
  EXPECT_FALSE(r.ok);
  EXPECT_EQ(r.event.kind, scan::SafetyEventKind::kNonFiniteSensor);
  EXPECT_TRUE(r.event.stop);
  EXPECT_FALSE(r.joint_state_trusted);  // no braking on a joint state that is not there

  auto bad_ft = ft;
  bad_ft.valid = false;
  r = scan::check_sensors(js, bad_ft, 0.999, caps, lim);
  EXPECT_EQ(r.event.kind, scan::SafetyEventKind::kNonFiniteSensor);
  EXPECT_TRUE(r.joint_state_trusted);

  bad_ft = ft;
  bad_ft.t = 1.0 - 0.006;
  r = scan::check_sensors(js, bad_ft, 0.999, caps, lim);
  EXPECT_EQ(r.event.kind, scan::SafetyEventKind::kStaleSensor);
  EXPECT_NEAR(r.event.value, 0.006, 1e-12);
  EXPECT_TRUE(r.joint_state_trusted);

  r = scan::check_sensors(js, ft, 1.0, caps, lim);  // the joint state did not advance
  EXPECT_EQ(r.event.kind, scan::SafetyEventKind::kStaleSensor);
  EXPECT_FALSE(r.joint_state_trusted);
  EXPECT_TRUE(scan::check_sensors(js, ft, -1.0, caps, lim).ok);  // the first cycle has no previous one

  bad = js;
  bad.q[2] = 2.01;
  r = scan::check_sensors(bad, ft, 0.999, caps, lim);
  EXPECT_EQ(r.event.kind, scan::SafetyEventKind::kJointPositionStop);
  EXPECT_EQ(r.event.index, 2);
  EXPECT_EQ(r.event.limit, 2.0);
  EXPECT_NE(r.message.find("joint 3"), std::string::npos) << r.message;

  bad = js;
  bad.dq[6] = -1.5;
  r = scan::check_sensors(bad, ft, 0.999, caps, lim);
  EXPECT_EQ(r.event.kind, scan::SafetyEventKind::kJointVelocityStop);
  EXPECT_EQ(r.event.index, 6);
  EXPECT_TRUE(r.joint_state_trusted);

  EXPECT_TRUE(scan::check_sensed_force(lim.force_stop_N, 1.0, lim).ok);
  r = scan::check_sensed_force(lim.force_stop_N + 0.1, 1.0, lim);
  EXPECT_EQ(r.event.kind, scan::SafetyEventKind::kForceStop);
}

TEST(ScanSafetyEventLog, RepeatsOfANonStoppingEventAreMergedStopsAreAppended) {
  std::vector<scan::SafetyEvent> events;
  scan::SafetyEventLog log(events);
  log.note(scan::SafetyEventKind::kTorqueSaturated, 1.0, 2, 90.0, 78.3, false);
  log.note(scan::SafetyEventKind::kWorkspaceProjection, 1.5, -1, 0.01, 0.0, false);
  log.note(scan::SafetyEventKind::kTorqueSaturated, 2.0, 4, 20.0, 10.8, false);
  log.note(scan::SafetyEventKind::kTorqueSaturated, 3.0, 1, 0.0, 0.0, true);
  ASSERT_EQ(events.size(), 3u);
  EXPECT_EQ(events[0].count, 2);
  EXPECT_EQ(events[0].t_s, 1.0);  // the first occurrence's
  EXPECT_EQ(events[0].index, 2);
  EXPECT_TRUE(events[2].stop);
}

namespace {

// A phase machine over a two-sample reference at the Panda's initial posture (no arm: the
// test supplies the sensing).
struct PhaseBench {
  scan::ScanConfig config = bench::default_bench_scan_config();
  control::RobotModel model = scan::load_robot_model("", config);
  scan::ReferenceTrajectory ref;
  scan::PreflightResult preflight;
  scan::PhantomFrame frame{config.base_from_phantom};
  std::vector<scan::SafetyEvent> event_list;
  scan::SafetyEventLog events{event_list};
  control::RobotData data = model.make_data();
  arm::JointState js;

  explicit PhaseBench(const scan::RunnerOptions& runner) {
    config.runner = runner;
    scan::ReferenceSample a, b;
    b.t = 1.0;
    b.position.x() = 0.01;
    ref.samples = {a, b};
    preflight.start_q = preflight.clearance_q = bench::SimulatedBenchConfig().initial_q;
    js.q = bench::SimulatedBenchConfig().initial_q;
    control::update(model, data, js.q, js.dq);
  }
};

}  // namespace

TEST(ScanPhaseMachine, TheBiasAveragesTheForceThenTheMoveLiftsFromThere) {
  PhaseBench bench(scan::RunnerOptions{});
  bench.config.contact.ft_bias_samples = 4;
  scan::MotionDrives drives(1e-3, bench.config);
  scan::PhaseMachine m(bench.model, bench.config, bench.ref, bench.preflight, bench.frame, drives, bench.events,
                       1e-3, 0.0);
  EXPECT_EQ(m.phase(), scan::ScanPhase::kBias);
  EXPECT_TRUE(m.posture_direct());
  const Vector3d f_s = Vector3d::Zero();
  for (int k = 0; k < 4; ++k) {
    const Vector3d raw(1.0 + k, 0.0, -2.0);
    const scan::PhaseSensing s{1e-3 * k, bench.js, raw, bench.data, f_s};
    const auto& cmd = m.step(s);
    EXPECT_EQ(cmd.target_p, bench.data.position);  // held where it started
    EXPECT_FALSE(m.complete(s, {false, 0.0, 0.0}));
  }
  EXPECT_EQ(m.phase(), scan::ScanPhase::kMoveToStart);
  EXPECT_EQ(m.ft_bias(), Vector3d(2.5, 0.0, -2.0));
  EXPECT_DOUBLE_EQ(m.phase_start_s()[static_cast<int>(scan::ScanPhase::kMoveToStart)], 3e-3);
  EXPECT_EQ(m.phase_start_s()[static_cast<int>(scan::ScanPhase::kApproach)], -1.0);
}

TEST(ScanPhaseMachine, APhaseThatDoesNotCompleteInItsBudgetStopsTheScan) {
  scan::RunnerOptions runner;
  runner.bias_budget_s = 0.05;
  PhaseBench bench(runner);
  bench.config.contact.ft_bias_samples = 1000;  // the bias cannot complete in its budget
  scan::MotionDrives drives(1e-3, bench.config);
  scan::PhaseMachine m(bench.model, bench.config, bench.ref, bench.preflight, bench.frame, drives, bench.events,
                       1e-3, 0.0);
  const Vector3d zero = Vector3d::Zero();
  std::optional<scan::ScanStop> stop;
  double t = 0.0;
  for (int k = 0; k < 200 && !stop; ++k) {
    t = 1e-3 * k;
    const scan::PhaseSensing s{t, bench.js, zero, bench.data, zero};
    m.step(s);
    stop = m.complete(s, {false, 0.0, 0.0});
  }
  ASSERT_TRUE(stop);
  EXPECT_FALSE(stop->safety);  // a runtime failure, not a safety stop
  EXPECT_GT(t, 0.05);          // the first cycle past the budget
  EXPECT_LT(t, 0.0515);
  EXPECT_NE(stop->reason.find("the bias phase did not complete in 0 s"), std::string::npos) << stop->reason;
  ASSERT_EQ(bench.event_list.size(), 1u);
  EXPECT_EQ(bench.event_list[0].kind, scan::SafetyEventKind::kPhaseTimeout);
  EXPECT_TRUE(bench.event_list[0].stop);
  // The whole run's budget: the reference's duration + run_budget_margin_s past the start.
  EXPECT_FALSE(m.watchdog(1.0 + runner.run_budget_margin_s));
  EXPECT_TRUE(m.watchdog(1.0 + runner.run_budget_margin_s + 1e-6));
}
