// Redundancy resolution along a path (control/path_redundancy), on 64 s of the soft-tissue sweep
// that crosses the patient's left flank at the default bench placement
// (examples/paths/soft-tissue-flank-excerpt.json). A chain of single inverse-kinematics
// solutions, each seeded by the last, runs the Panda's wrist (joint 6) toward its upper limit
// there and then has to jump to another branch; the arm, following that chain, stopped at
// joint 6's limit. The resolved chain stays on one branch, away from the limits, and the arm
// follows the excerpt to the end.
#include <gtest/gtest.h>

#include <cmath>

#include <Eigen/SVD>

#include "control/inverse_kinematics.h"
#include "control/path_redundancy.h"
#include "scan/preflight.h"
#include "scan/reference_trajectory.h"
#include "scan/robot_loader.h"
#include "scan/scan_config.h"
#include "scan/scan_runner.h"
#include "bench/simulated_bench.h"
#include "sim/phantom.h"
#include "sim/simulated_arm.h"
#include "arm_support.h"

using namespace robus;

namespace {
const std::string kFlank = ROBUS_EXAMPLES_DIR "/paths/soft-tissue-flank-excerpt.json";

struct Targets {
  std::vector<Eigen::Isometry3d> poses;  // base frame
  std::vector<double> times;
};

// A pose every 0.5 s of the reference, in the base frame.
Targets sample_targets(const scan::ReferenceTrajectory& ref, const scan::ScanConfig& config) {
  Targets t;
  std::size_t cursor = 0;
  for (double s = 0.0; s <= ref.duration(); s += 0.5) {
    const auto p = ref.sample(s, cursor);
    Eigen::Isometry3d x = Eigen::Isometry3d::Identity();
    x.translation() = p.position;
    x.linear() = p.orientation.toRotationMatrix();
    t.poses.push_back(config.base_from_phantom * x);
    t.times.push_back(s);
  }
  return t;
}

control::Vector7d middle_of_ranges(const control::RobotModel& model) {
  control::Vector7d m;
  for (int i = 0; i < control::kDof; ++i) m[i] = 0.5 * (model.joint_limits()[i].lower + model.joint_limits()[i].upper);
  return m;
}
}  // namespace

TEST(PathRedundancy, KeepsTheFlankSweepOnOneBranchAwayFromTheJointLimits) {
  const scan::ScanConfig config = bench::default_bench_scan_config();
  const auto model = scan::load_robot_model("", config);
  const auto ref = scan::read_path_reference(kFlank, config.safety.force_cap_N);
  const Targets targets = sample_targets(ref, config);
  ASSERT_GE(targets.poses.size(), 100u);

  control::PathRedundancyOptions o;
  o.ik.joint_margin_rad = config.safety.planning_joint_margin_rad;
  const auto r = control::resolve_path_redundancy(model, targets.poses, targets.times, bench::SimulatedBenchConfig().initial_q,
                                                  middle_of_ranges(model), o);
  ASSERT_TRUE(r.reachable);
  EXPECT_EQ(r.jumps, 0);
  EXPECT_GE(r.min_joint_margin_rad, 0.2);
  EXPECT_LE(r.max_step_rad, o.max_step_rad);
  EXPECT_LE(r.worst_position_error_m, 0.2e-3);
  EXPECT_LE(r.worst_orientation_error_rad, 0.2 * M_PI / 180.0);

  // Along the self-motion (the Jacobian's null vector), no joint moves faster than the link
  // rate: the posture task can follow the chain.
  control::RobotData data = model.make_data();
  double fastest_self_motion = 0.0;
  for (std::size_t i = 1; i < r.q.size(); ++i) {
    control::update_kinematics(model, data, r.q[i - 1]);
    const Eigen::JacobiSVD<control::Matrix6x7d> svd(data.J, Eigen::ComputeFullV);
    const control::Vector7d v = svd.matrixV().col(control::kDof - 1);
    const double self = (v * v.dot(r.q[i] - r.q[i - 1])).cwiseAbs().maxCoeff();
    fastest_self_motion = std::max(fastest_self_motion, self / (targets.times[i] - targets.times[i - 1]));
  }
  EXPECT_LE(fastest_self_motion, o.link_rate_rad_per_s + 1e-9);

  // What a chain of single solutions does on the same poses (each seeded by the last, pulled
  // toward the middle of the ranges, as the preflight did before): it comes much closer to a
  // limit, or jumps.
  control::InverseKinematicsOptions ik = o.ik;
  control::Vector7d seed = bench::SimulatedBenchConfig().initial_q;
  double greedy_margin = 1e9, greedy_step = 0.0;
  for (std::size_t i = 0; i < targets.poses.size(); ++i) {
    const auto s = control::solve_inverse_kinematics(model, data, targets.poses[i], seed, middle_of_ranges(model), ik);
    ASSERT_TRUE(s.converged) << "pose " << i;
    greedy_margin = std::min(greedy_margin, control::joint_limit_margin(model, s.q));
    if (i > 0) greedy_step = std::max(greedy_step, (s.q - seed).cwiseAbs().maxCoeff());
    seed = s.q;
  }
  std::printf("flank excerpt: resolved chain margin %.3f rad, largest step %.3f rad; greedy chain margin %.3f rad, "
              "largest step %.3f rad\n",
              r.min_joint_margin_rad, r.max_step_rad, greedy_margin, greedy_step);
  EXPECT_TRUE(greedy_margin < 0.5 * r.min_joint_margin_rad || greedy_step > o.max_step_rad);
}

TEST(PathRedundancy, NamesTheFirstPoseNoConfigurationReaches) {
  const scan::ScanConfig config = bench::default_bench_scan_config();
  const auto model = scan::load_robot_model("", config);
  const auto ref = scan::read_path_reference(kFlank, config.safety.force_cap_N);
  Targets targets = sample_targets(ref, config);
  targets.poses.resize(20);
  targets.times.resize(20);
  targets.poses[12].translation() += Eigen::Vector3d(0.0, 0.0, 0.8);  // 0.8 m up: out of reach
  const auto r = control::resolve_path_redundancy(model, targets.poses, targets.times, bench::SimulatedBenchConfig().initial_q,
                                                  middle_of_ranges(model));
  EXPECT_FALSE(r.reachable);
  EXPECT_EQ(r.unreachable_index, 12u);
  EXPECT_GT(r.best_failure.position_error_m, 0.01);  // the arm stretched toward it, still centimetres short
  EXPECT_THROW(control::resolve_path_redundancy(model, targets.poses, {0.0}, bench::SimulatedBenchConfig().initial_q,
                                                middle_of_ranges(model)),
               std::invalid_argument);
}

TEST(PathRedundancy, TheArmFollowsTheFlankSweepToItsEnd) {
  const scan::ScanConfig config = bench::default_bench_scan_config();
  const auto model = scan::load_robot_model("", config);
  const auto ref = scan::read_path_reference(kFlank, config.safety.force_cap_N);
  static const sim::Phantom phantom;
  auto options = bench::simulated_arm_options(config, bench::SimulatedBenchConfig());
  options.images = false;
  sim::SimulatedArm arm(test::panda_urdf(), phantom, test::with_probe_of(options, model));
  const auto pre = scan::preflight(model, ref, config, arm.joint_state().q);
  EXPECT_EQ(pre.branch_changes, 0);
  scan::ScanRunner runner(model, config, ref, pre);
  const auto result = runner.run(arm);
  EXPECT_TRUE(result.completed) << result.stop_reason;
  EXPECT_FALSE(result.safety_stop) << result.stop_reason;
  ASSERT_TRUE(result.session.joint_state.has_value());
  double margin = 1e9;
  const auto& q = result.session.joint_state->q;
  for (Eigen::Index i = 0; i < q.rows(); ++i)
    margin = std::min(margin, control::joint_limit_margin(model, q.row(i).transpose()));
  std::printf("flank excerpt on the arm: closest joint margin %.3f rad, mean position error [%.2f %.2f %.2f] mm, "
              "peak force %.1f N\n",
              margin, 1e3 * result.position_error_m.mean.x(), 1e3 * result.position_error_m.mean.y(),
              1e3 * result.position_error_m.mean.z(), result.peak_force_N);
  EXPECT_GE(margin, 0.1);
  EXPECT_LT(result.position_error_m.mean.maxCoeff(), 3e-3);
  EXPECT_LE(result.peak_force_N, config.safety.force_cap_N);
}
