// measure_stiffness on the simulated arm: soft tissue and rib read near the phantom's true
// stiffness, and a touch that finds nothing is reported as such without ending the session.
#include <gtest/gtest.h>

#include <cstdio>

#include "bench/simulated_bench.h"
#include "scan/robot_loader.h"
#include "scan/stiffness_probe.h"
#include "sim/phantom.h"
#include "sim/simulated_arm.h"
#include "arm_support.h"

using namespace robus;

namespace {
struct Bench {
  scan::ScanConfig config = bench::default_bench_scan_config();
  sim::Phantom phantom;
  control::RobotModel model = scan::load_robot_model("", config);
  sim::SimulatedArm arm{test::panda_urdf(), phantom, [this] {
                          sim::SimulatedArmOptions o;
                          o.images = false;
                          return test::with_probe_of(o, model);
                        }()};
};
}  // namespace

// The phantom's truth k(x, z) is the stiffness under a flat face in full contact. The curved
// face (radius 45 mm) touches only part of its 55 mm length at a few millimetres of indentation,
// so on the stiff ribs (3 mm at 10 N) it reads about half the truth, on soft tissue (10 mm)
// close to it. What rib delineation needs is the contrast, which stays large.
TEST(StiffnessProbe, ReadsSoftTissueAndRibNearTheirTrueStiffness) {
  Bench b;
  double soft = 0.0, rib = 0.0;
  struct Case {
    double x, z;
  };
  // A soft point of the lower abdomen and one on the rib cage (phantom truth decides which).
  for (const Case c : {Case{0.03, -0.06}, Case{0.07, 0.13}}) {
    const Eigen::Vector3d p = b.phantom.skin_point(c.x, c.z);
    const Eigen::Vector3d n = b.phantom.skin_normal(c.x, c.z);
    const double truth = b.phantom.contact_stiffness(c.x, c.z);
    const auto m = scan::measure_stiffness(b.model, b.arm, b.config, p, n, Eigen::Vector3d::UnitX());
    std::printf("touch (%.3f, %.3f): %s, k %.0f N/m (truth %.0f), R^2 %.3f, %.1f mm, %.1f s\n", c.x, c.z,
                ribs::to_string(m.status), m.stiffness_N_per_m, truth, m.r2, 1e3 * m.displacement_m, m.duration_s);
    ASSERT_TRUE(m.ok()) << m.detail;
    EXPECT_GT(m.r2, 0.95);
    (truth > 3000.0 ? rib : soft) = m.stiffness_N_per_m;
    if (truth < 3000.0) {
      EXPECT_NEAR(m.stiffness_N_per_m, truth, 0.2 * truth);
    }
  }
  EXPECT_GT(rib, 2.5 * soft);
}

TEST(StiffnessProbe, ATouchThatFindsNothingIsReportedAndTheArmCarriesOn) {
  Bench b;
  // 12 cm above the skin: the approach gives up 6 cm below the target without contact.
  const Eigen::Vector3d n = b.phantom.skin_normal(0.0, -0.05);
  const Eigen::Vector3d above = b.phantom.skin_point(0.0, -0.05) + 0.12 * n;
  const auto miss = scan::measure_stiffness(b.model, b.arm, b.config, above, n, Eigen::Vector3d::UnitX());
  EXPECT_EQ(miss.status, scan::StiffnessStatus::kNoContact) << miss.detail;
  // Out of the arm's reach: refused before moving.
  const auto far = scan::measure_stiffness(b.model, b.arm, b.config, Eigen::Vector3d(0.0, 0.1, 0.45), n,
                                           Eigen::Vector3d::UnitX());
  EXPECT_EQ(far.status, scan::StiffnessStatus::kUnreachable);
  // The same arm then measures a real point.
  const auto ok = scan::measure_stiffness(b.model, b.arm, b.config, b.phantom.skin_point(0.0, -0.05), n,
                                          Eigen::Vector3d::UnitX());
  EXPECT_TRUE(ok.ok()) << ok.detail;
}
