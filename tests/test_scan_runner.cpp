// The scan runner on the simulated arm: a short planned stretch over the soft abdomen is
// followed within the paper's error budget, the force never passes the cap, a frozen F/T stops
// the arm with the recording kept, and the preflight refuses what the arm cannot reach.
#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

#include "control/inverse_kinematics.h"
#include "core/errors.h"
#include "bench/simulated_bench.h"
#include "scan/preflight.h"
#include "scan/reference_trajectory.h"
#include "scan/robot_loader.h"
#include "scan/scan_config.h"
#include "scan/scan_observer.h"
#include "scan/scan_runner.h"
#include "sim/phantom.h"
#include "sim/simulated_arm.h"
#include "arm_support.h"

using namespace robus;

namespace {
const std::string kExcerpt = ROBUS_EXAMPLES_DIR "/paths/transverse-excerpt.json";

sim::SimulatedArmOptions sim_options(const scan::ScanConfig& c, const bench::SimulatedBenchConfig& b) {
  sim::SimulatedArmOptions o;
  o.base_from_phantom = c.base_from_phantom;
  o.images = false;
  o.fault_ft_freeze_at_s = b.fault_ft_freeze_at_s;
  o.fault_ft_nonfinite_at_s = b.fault_ft_nonfinite_at_s;
  return o;
}

scan::ScanResult run(const scan::ScanConfig& config, const scan::ReferenceTrajectory& ref,
                     const bench::SimulatedBenchConfig& bench_config = {}) {
  static const sim::Phantom phantom;
  const control::RobotModel model = scan::load_robot_model("", config);
  sim::SimulatedArm arm(test::panda_urdf(), phantom, test::with_probe_of(sim_options(config, bench_config), model));
  const auto pre = scan::preflight(model, ref, config, arm.joint_state().q);
  scan::ScanRunner runner(model, config, ref, pre);
  return runner.run(arm);
}
}  // namespace

TEST(ScanConfig, DefaultsAreValidAndMistakesAreRefused) {
  const auto c = scan::parse_scan_config(nlohmann::json::object(), "<defaults>");
  EXPECT_DOUBLE_EQ(c.safety.force_cap_N, 20.0);
  // No calibration given: the scan layer leaves it to the arm's bench, which places the phantom.
  EXPECT_FALSE(c.calibration_given);
  EXPECT_TRUE(bench::default_bench_scan_config().base_from_phantom.isApprox(
      sim::SimulatedArmOptions::default_phantom_placement()));
  // The effective configuration written into sessions parses back to the same values.
  const auto again = scan::parse_scan_config(scan::scan_config_json(c), "<round trip>");
  EXPECT_DOUBLE_EQ(again.gains.kp_motion_translation, c.gains.kp_motion_translation);
  EXPECT_DOUBLE_EQ(again.modulation.beta, c.modulation.beta);
  EXPECT_THROW(scan::parse_scan_config({{"safety", {{"force_cap_N", 30.0}, {"force_stop_N", 25.0}}}}, "c.json"),
               InputError);
  // The runner's tuning numbers: today's values by default, written out and read back.
  const scan::RunnerOptions& o = c.runner;
  EXPECT_EQ(o.bias_budget_s, 10.0);
  EXPECT_EQ(o.move_budget_s, 120.0);
  EXPECT_EQ(o.approach_budget_margin_s, 10.0);
  EXPECT_EQ(o.release_budget_s, 15.0);
  EXPECT_EQ(o.retract_budget_s, 30.0);
  EXPECT_EQ(o.run_budget_margin_s, 180.0);
  EXPECT_EQ(o.reserve_margin_s, 60.0);
  EXPECT_EQ(o.lift_settle_m, 2e-3);
  EXPECT_EQ(o.standoff_settle_m, 3e-3);
  EXPECT_EQ(o.standoff_settle_far_m, 5e-3);
  EXPECT_EQ(o.standoff_settle_s, 2.0);
  EXPECT_EQ(o.rest_speed_m_per_s, 5e-3);
  EXPECT_EQ(o.force_ramp_timeout_s, 3.0);
  EXPECT_EQ(o.posture_accel_rad_per_s2, 1.0);
  EXPECT_EQ(o.posture_jerk_rad_per_s3, 5.0);
  EXPECT_EQ(o.pose_recenter_rad, 0.05);
  EXPECT_EQ(o.brake_min_cycles, 300);
  EXPECT_EQ(o.progress_every_cycles, 100);
  const auto tuned = scan::parse_scan_config(
      {{"runner", {{"move_budget_s", 60.0}, {"brake_min_cycles", 0}, {"standoff_settle_far_m", 4e-3}}}}, "c.json");
  EXPECT_EQ(tuned.runner.move_budget_s, 60.0);
  EXPECT_EQ(tuned.runner.brake_min_cycles, 0);
  const auto tuned_again = scan::parse_scan_config(scan::scan_config_json(tuned), "<round trip>");
  EXPECT_EQ(tuned_again.runner.move_budget_s, 60.0);
  EXPECT_EQ(tuned_again.runner.standoff_settle_far_m, 4e-3);
  EXPECT_EQ(tuned_again.runner.progress_every_cycles, 100);
  EXPECT_THROW(scan::parse_scan_config({{"runner", {{"move_budget_s", 0.0}}}}, "c.json"), InputError);
  EXPECT_THROW(scan::parse_scan_config({{"runner", {{"standoff_settle_far_m", 1e-3}}}}, "c.json"), InputError);
  EXPECT_THROW(scan::parse_scan_config({{"runner", {{"progress_every_cycles", 0}}}}, "c.json"), InputError);
  EXPECT_THROW(scan::parse_scan_config({{"runner", {{"settle_m", 1e-3}}}}, "c.json"), InputError);
  EXPECT_THROW(scan::parse_scan_config({{"gains", {{"kp_motion_translaton", 1.0}}}}, "c.json"), InputError);
  EXPECT_THROW(scan::parse_scan_config({{"tool", {{"translation_m", {0, 0, 0.1}}, {"rotation_wxyz", {1, 1, 0, 0}}}}},
                                       "c.json"),
               InputError);
}

TEST(ScanConfig, TheArmDecidesTheFrictionDefaults) {
  const auto configured = [](const nlohmann::json& doc, const std::string& robot) {
    bench::ToolConfiguration c;
    c.scan = scan::parse_scan_config(doc, "<test>");
    c.bench = bench::read_bench_config(c.scan, "<test>");
    bench::apply_robot_defaults(c, robot);
    return c;
  };
  using robot::JointFrictionModel;
  // The Panda: the honest bench (Gaz et al.'s identified friction in the plant), fed forward.
  const bench::ToolConfiguration panda = configured(nlohmann::json::object(), "panda");
  EXPECT_EQ(panda.bench.friction.model, JointFrictionModel::kGazSigmoid);
  EXPECT_NEAR(panda.bench.friction.phi1[3], 1.2794, 1e-4);
  EXPECT_EQ(panda.scan.compensation.friction.model, JointFrictionModel::kGazSigmoid);
  EXPECT_DOUBLE_EQ(panda.bench.joint_friction[0], 0.15);
  // Another arm: no feed-forward of the Panda's friction, the plant's Coulomb friction alone.
  const bench::ToolConfiguration iiwa = configured(nlohmann::json::object(), "iiwa14");
  EXPECT_EQ(iiwa.bench.friction.model, JointFrictionModel::kNone);
  EXPECT_EQ(iiwa.scan.compensation.friction.model, JointFrictionModel::kNone);
  // What the configuration says stays, on either arm.
  const nlohmann::json doc = {{"sim", {{"friction_model", "none"}}}, {"compensation", {{"friction_model", "panda_identified"}}}};
  const bench::ToolConfiguration given_panda = configured(doc, "panda"), given_iiwa = configured(doc, "iiwa14");
  EXPECT_EQ(given_panda.bench.friction.model, JointFrictionModel::kNone);
  EXPECT_EQ(given_iiwa.scan.compensation.friction.model, JointFrictionModel::kGazSigmoid);
}

TEST(InverseKinematics, ReachesAPoseInsideTheLimitsAndReportsAnUnreachableOne) {
  scan::ScanConfig c = bench::default_bench_scan_config();
  const auto model = scan::load_robot_model("", c);
  auto data = model.make_data();
  const control::Vector7d q0 = bench::SimulatedBenchConfig().initial_q;
  control::update(model, data, q0, control::Vector7d::Zero());
  Eigen::Isometry3d target = Eigen::Isometry3d::Identity();
  target.linear() = data.rotation;
  target.translation() = data.position + Eigen::Vector3d(0.15, 0.10, -0.20);
  const auto r = control::solve_inverse_kinematics(model, data, target, q0, q0);
  EXPECT_TRUE(r.converged);
  EXPECT_LT(r.position_error_m, 2e-4);
  EXPECT_EQ(r.q, control::clamp_to_limits(model, r.q, 0.05));
  target.translation() = Eigen::Vector3d(1.5, 0.0, 0.3);  // beyond the Panda's reach
  const auto far = control::solve_inverse_kinematics(model, data, target, q0, q0);
  EXPECT_FALSE(far.converged);
  EXPECT_GT(far.position_error_m, 0.3);
}

TEST(ScanRunner, FollowsAPlannedStretchWithinThePapersErrorBudget) {
  scan::ScanConfig config = bench::default_bench_scan_config();
  const auto ref = scan::read_path_reference(kExcerpt, config.safety.force_cap_N);
  const auto r = run(config, ref);
  ASSERT_TRUE(r.completed) << r.stop_reason;
  EXPECT_FALSE(r.safety_stop);
  std::printf("excerpt: position error mean [%.2f %.2f %.2f] mm, force error mean [%.2f %.2f %.2f] N, "
              "orientation [%.2f %.2f %.2f] deg, peak %.1f N\n",
              1e3 * r.position_error_m.mean.x(), 1e3 * r.position_error_m.mean.y(), 1e3 * r.position_error_m.mean.z(),
              r.force_error_N.mean.x(), r.force_error_N.mean.y(), r.force_error_N.mean.z(),
              r.orientation_error_deg.mean.x(), r.orientation_error_deg.mean.y(), r.orientation_error_deg.mean.z(),
              r.peak_force_N);
  EXPECT_LT(r.position_error_m.mean.maxCoeff(), 2e-3);
  EXPECT_LT(r.orientation_error_deg.mean.maxCoeff(), 1.0);
  EXPECT_LT(r.force_error_N.mean.maxCoeff(), 0.5);
  EXPECT_LT(r.peak_force_N, config.safety.force_cap_N);
  EXPECT_GT(r.force_error_N.samples, 3500u);  // about 4 s of contact at 1 kHz
  // The session holds the whole run, in the phantom frame, and ends lifted off the skin.
  ASSERT_TRUE(r.session.probe_pose && r.session.wrench && r.session.joint_state && r.session.commands);
  EXPECT_EQ(io::validate(r.session), "");
  EXPECT_NEAR(r.session.probe_pose->t.back() - r.session.probe_pose->t.front(), r.duration_s, 1e-9);
  EXPECT_LT(r.session.wrench->force.back().norm(), 1.0);
}

// The recording holds the projected errors themselves (commands position_error, orientation_error,
// force_error): recorded every cycle, the mean of their absolute values is the summary's mean.
TEST(ScanRunner, RecordsTheProjectedErrorsItsSummaryAverages) {
  scan::ScanConfig config = bench::default_bench_scan_config();
  config.record_rate_hz = 1000.0;  // every cycle of the 1 kHz simulated arm
  const auto ref = scan::read_path_reference(kExcerpt, config.safety.force_cap_N);
  const auto r = run(config, ref);
  ASSERT_TRUE(r.completed) << r.stop_reason;
  ASSERT_TRUE(r.session.commands);
  const auto& ch = r.session.commands->channels;
  struct Case {
    const char* channel;
    const scan::AxisStatistics& stats;
  };
  for (const Case& c : {Case{"position_error", r.position_error_m}, Case{"orientation_error", r.orientation_error_deg},
                        Case{"force_error", r.force_error_N}}) {
    ASSERT_TRUE(ch.count(c.channel)) << c.channel;
    const Eigen::MatrixXd& m = ch.at(c.channel);
    ASSERT_EQ(m.cols(), 3);
    ASSERT_EQ(static_cast<std::size_t>(m.rows()), r.session.commands->t.size());
    for (int k = 0; k < 3; ++k) {
      double sum = 0.0;
      std::size_t n = 0;
      for (Eigen::Index i = 0; i < m.rows(); ++i)
        if (std::isfinite(m(i, k))) {
          sum += std::abs(m(i, k));
          ++n;
        }
      EXPECT_EQ(n, c.stats.samples) << c.channel << " axis " << k;
      ASSERT_GT(n, 1000u);
      EXPECT_NEAR(sum / n, c.stats.mean[k], 1e-6 * std::max(1.0, c.stats.mean[k]) + 1e-7) << c.channel << " axis " << k;
    }
    // Outside the follow phase the channel is NaN (the first recorded cycle is the bias phase).
    EXPECT_TRUE(std::isnan(m(0, 0))) << c.channel;
  }
}

TEST(ScanRunner, AFrozenForceSensorStopsTheArmAndTheRecordingSurvives) {
  scan::ScanConfig config = bench::default_bench_scan_config();
  bench::SimulatedBenchConfig faulty;
  faulty.fault_ft_freeze_at_s = 3.0;
  const auto ref = scan::read_path_reference(kExcerpt, config.safety.force_cap_N);
  const auto r = run(config, ref, faulty);
  EXPECT_TRUE(r.safety_stop);
  EXPECT_FALSE(r.completed);
  ASSERT_FALSE(r.events.empty());
  EXPECT_EQ(r.events.back().kind, scan::SafetyEventKind::kStaleSensor);
  EXPECT_TRUE(r.events.back().stop);
  // Stopped within the staleness limit of the freeze, and the samples up to it are kept.
  EXPECT_NEAR(r.events.back().t_s, 3.0 + config.safety.stale_sensor_s, 2e-3);
  ASSERT_TRUE(r.session.probe_pose);
  EXPECT_GE(r.session.probe_pose->t.back(), 3.0);
  EXPECT_EQ(io::validate(r.session), "");
}

namespace {

// A transport that fails: the simulated arm, whose link breaks after `fail_at_s` (every call
// then throws what a lost Redis connection would, std::runtime_error, not a robus error).
class BreakingArm : public arm::Arm {
 public:
  BreakingArm(arm::Arm& inner, double fail_at_s) : inner_(inner), fail_at_s_(fail_at_s) {}
  arm::ArmInfo info() const override { return inner_.info(); }
  double cycle_s() const override { return inner_.cycle_s(); }
  arm::JointState joint_state() const override { check(); return inner_.joint_state(); }
  arm::ForceTorque wrench() const override { check(); return inner_.wrench(); }
  void command(const arm::Vector7d& tau) override { check(); inner_.command(tau); }
  bool gravity_compensated() const override { return inner_.gravity_compensated(); }
  void wait_cycle() override {
    check();
    inner_.wait_cycle();
    if (inner_.joint_state().t >= fail_at_s_) broken_ = true;
  }
  bool broken() const { return broken_; }

 private:
  void check() const {
    if (broken_) throw std::runtime_error("connection to the driver lost");
  }
  arm::Arm& inner_;
  double fail_at_s_;
  bool broken_ = false;
};

}  // namespace

TEST(ScanRunner, ATransportFailureIsASafetyStopAndTheRecordingSurvives) {
  scan::ScanConfig config = bench::default_bench_scan_config();
  const auto ref = scan::read_path_reference(kExcerpt, config.safety.force_cap_N);
  static const sim::Phantom phantom;
  const control::RobotModel model = scan::load_robot_model("", config);
  sim::SimulatedArm sim_arm(test::panda_urdf(), phantom,
                            test::with_probe_of(sim_options(config, bench::SimulatedBenchConfig()), model));
  BreakingArm arm(sim_arm, 4.0);
  const auto pre = scan::preflight(model, ref, config, arm.joint_state().q);
  scan::ScanRunner runner(model, config, ref, pre);
  const scan::ScanResult r = runner.run(arm);
  EXPECT_TRUE(arm.broken());
  EXPECT_TRUE(r.safety_stop);
  EXPECT_FALSE(r.completed);
  EXPECT_NE(r.stop_reason.find("connection to the driver lost"), std::string::npos) << r.stop_reason;
  ASSERT_FALSE(r.events.empty());
  EXPECT_EQ(r.events.back().kind, scan::SafetyEventKind::kArmFailure);
  EXPECT_TRUE(r.events.back().stop);
  EXPECT_NEAR(r.events.back().t_s, 4.0, 2e-3);
  // The session holds everything up to the failure.
  ASSERT_TRUE(r.session.probe_pose);
  EXPECT_NEAR(r.session.probe_pose->t.back(), 4.0, 2e-3);
  EXPECT_EQ(io::validate(r.session), "");
}

// The frames come from the image source, not from the arm: the simulated arm is both, and a run
// given no source records no frame even though the probe renders them.
TEST(ScanRunner, RecordsTheFramesOfItsImageSourceAndNoneWithout) {
  scan::ScanConfig config = bench::default_bench_scan_config();
  const auto ref = scan::read_path_reference(kExcerpt, config.safety.force_cap_N);
  static const sim::Phantom phantom;
  const control::RobotModel model = scan::load_robot_model("", config);
  sim::SimulatedArmOptions o = sim_options(config, bench::SimulatedBenchConfig());
  o.images = true;
  o.probe.width_px = o.probe.height_px = 64;
  for (const bool with_source : {true, false}) {
    sim::SimulatedArm arm(test::panda_urdf(), phantom, test::with_probe_of(o, model));
    const auto pre = scan::preflight(model, ref, config, arm.joint_state().q);
    scan::ScanRunner runner(model, config, ref, pre);
    const scan::ScanResult r = with_source ? runner.run(arm, &arm) : runner.run(arm);
    ASSERT_TRUE(r.completed) << r.stop_reason;
    if (with_source) {
      ASSERT_TRUE(r.session.ultrasound);
      // 7 Hz over the whole run (the frames in contact and the empty ones off the skin).
      EXPECT_NEAR(static_cast<double>(r.images), 7.0 * r.duration_s, 2.0);
      EXPECT_EQ(r.session.ultrasound->width, 64);
      EXPECT_EQ(io::validate(r.session), "");
    } else {
      EXPECT_EQ(r.images, 0u);
      EXPECT_FALSE(r.session.ultrasound);
    }
  }
}

// An observer (e.g. the live OpenIGTLink view) sees every recorded sample with the probe pose
// that was recorded, and every new frame exactly once.
TEST(ScanRunner, ShowsItsObserverEveryRecordedSampleAndEveryNewFrameOnce) {
  struct Watcher : scan::ScanObserver {
    std::vector<double> t;
    std::vector<Eigen::Vector3d> p;
    std::vector<std::uint64_t> frames;
    std::vector<double> frame_t;
    void on_sample(double time, const Eigen::Isometry3d& probe_in_base) override {
      t.push_back(time);
      p.push_back(probe_in_base.translation());
    }
    void on_frame(const arm::UltrasoundFrame& f, const Eigen::Isometry3d&) override {
      frames.push_back(f.index);
      frame_t.push_back(f.t);
    }
  };
  scan::ScanConfig config = bench::default_bench_scan_config();
  config.record_rate_hz = 100.0;
  const auto ref = scan::read_path_reference(kExcerpt, config.safety.force_cap_N);
  static const sim::Phantom phantom;
  const control::RobotModel model = scan::load_robot_model("", config);
  sim::SimulatedArmOptions o = sim_options(config, bench::SimulatedBenchConfig());
  o.images = true;
  o.probe.width_px = o.probe.height_px = 32;
  sim::SimulatedArm arm(test::panda_urdf(), phantom, test::with_probe_of(o, model));
  const auto pre = scan::preflight(model, ref, config, arm.joint_state().q);
  scan::ScanRunner runner(model, config, ref, pre);
  Watcher w;
  w.t.reserve(100000);
  w.p.reserve(100000);
  w.frames.reserve(10000);
  w.frame_t.reserve(10000);
  scan::ScanRunOptions options;
  options.images = &arm;
  options.observer = &w;
  const scan::ScanResult r = runner.run(arm, options);
  ASSERT_TRUE(r.completed) << r.stop_reason;
  ASSERT_TRUE(r.session.probe_pose && r.session.ultrasound);
  const io::PoseStream& pose = *r.session.probe_pose;
  ASSERT_EQ(w.t.size(), pose.t.size());
  // The session is in the phantom frame, the observer is given the base frame.
  const Eigen::Isometry3d phantom_from_base = config.base_from_phantom.inverse();
  for (std::size_t i = 0; i < w.t.size(); i += 97) {
    EXPECT_EQ(w.t[i], pose.t[i]);
    EXPECT_LT((phantom_from_base * w.p[i] - pose.position[i]).norm(), 1e-9) << i;
  }
  ASSERT_EQ(w.frames.size(), r.images);
  EXPECT_EQ(w.frame_t, r.session.ultrasound->t);
  for (std::size_t i = 1; i < w.frames.size(); ++i) EXPECT_GT(w.frames[i], w.frames[i - 1]);
}

TEST(Preflight, RefusesPosesTheArmCannotReach) {
  scan::ScanConfig config = bench::default_bench_scan_config();
  auto ref = scan::read_path_reference(kExcerpt, config.safety.force_cap_N);
  const auto model = scan::load_robot_model("", config);
  // Far outside the workspace box.
  auto far = ref;
  for (auto& s : far.samples) s.position.z() += 1.0;
  EXPECT_THROW(scan::preflight(model, far, config, bench::SimulatedBenchConfig().initial_q), InputError);
  // Inside the box but out of reach: the box widened, the stretch moved 0.6 m to the side.
  config.safety.workspace_min_m = Eigen::Vector3d::Constant(-5.0);
  config.safety.workspace_max_m = Eigen::Vector3d::Constant(5.0);
  auto side = ref;
  for (auto& s : side.samples) s.position.x() += 0.9;
  try {
    scan::preflight(model, side, config, bench::SimulatedBenchConfig().initial_q);
    ADD_FAILURE() << "an unreachable path passed the preflight";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("unreachable"), std::string::npos) << e.what();
  }
  // The real stretch passes, with every posture inside the planning margin.
  const auto ok = scan::preflight(model, ref, config, bench::SimulatedBenchConfig().initial_q);
  EXPECT_GE(ok.min_joint_margin_rad, config.safety.planning_joint_margin_rad - 1e-9);
  EXPECT_GE(ok.poses_checked, 10);
}
