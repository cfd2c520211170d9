// The streaming POD estimator against the batch SVD of the snapshot matrix and against the
// known direction and magnitude of a generated force series.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>

#include "force/contact_direction.h"

using robus::force::ContactDirectionEstimator;
using robus::force::ContactDirectionOptions;
using robus::force::snapshot_pod;

namespace {

constexpr double kPi = 3.14159265358979323846;

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::acos(std::clamp(a.normalized().dot(b.normalized()), -1.0, 1.0)) * 180.0 / kPi;
}

// Force mostly along a slowly turning direction d(t) (a cone sweep of 40 degrees half-angle
// at 0.05 Hz), magnitude 8..18 N, plus isotropic Gaussian noise of 0.1 N. 1 kHz, 60 s.
struct Generated {
  std::vector<Eigen::Vector3d> force, direction;
  std::vector<double> magnitude;
};

Generated generate(unsigned seed, double noise = 0.1) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, noise);
  Generated g;
  const int n = 60000;
  for (int i = 0; i < n; ++i) {
    const double t = i * 1e-3;
    const double az = 2 * kPi * 0.05 * t, tilt = 40.0 * kPi / 180.0 * std::sin(2 * kPi * 0.02 * t);
    const Eigen::Vector3d d(std::sin(tilt) * std::cos(az), std::sin(tilt) * std::sin(az), -std::cos(tilt));
    const double m = 13.0 + 5.0 * std::sin(2 * kPi * 0.1 * t);
    g.direction.push_back(d);
    g.magnitude.push_back(m);
    g.force.push_back(m * d + Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
  }
  return g;
}

}  // namespace

TEST(ContactDirection, MatchesBatchSvdOfSnapshotMatrixIncludingStartup) {
  const Generated g = generate(7);
  const int window = 100;
  ContactDirectionEstimator est(ContactDirectionOptions{window});
  double worst_sigma_rel = 0.0, worst_angle = 0.0;
  for (std::size_t k = 0; k < 5000; ++k) {
    const auto& e = est.update(g.force[k]);
    const int m = std::min<int>(static_cast<int>(k) + 1, window);  // the paper's f_1..f_k start
    Eigen::Matrix3Xd S(3, m);
    for (int c = 0; c < m; ++c) S.col(c) = g.force[k + 1 - static_cast<std::size_t>(m) + static_cast<std::size_t>(c)];
    const auto ref = snapshot_pod(S);
    ASSERT_EQ(e.columns, m);
    if (k >= 2) {  // with fewer than 3 columns sigma3 (and sigma2) are exactly zero
      for (int i = 0; i < 3; ++i)
        worst_sigma_rel = std::max(worst_sigma_rel, std::abs(e.sigma[i] - ref.sigma[i]) / ref.sigma[i]);
    }
    worst_angle = std::max(worst_angle, angle_deg(e.n, ref.n));
  }
  std::printf("streaming vs batch SVD: worst sigma rel. error %.3g, worst angle %.3g deg\n", worst_sigma_rel, worst_angle);
  EXPECT_LT(worst_sigma_rel, 1e-6);
  EXPECT_LT(worst_angle, 1e-6);
}

TEST(ContactDirection, RecoversTurningDirectionWithin1DegAndSingularValuesWithin2Percent) {
  const Generated g = generate(42);
  const int window = 100;
  ContactDirectionEstimator est(ContactDirectionOptions{window});
  double worst_angle = 0.0, worst_sigma1 = 0.0;
  for (std::size_t k = 0; k < g.force.size(); ++k) {
    const auto& e = est.update(g.force[k]);
    if (k + 1 < static_cast<std::size_t>(window)) continue;
    // Truth over the window: the mean direction, and sigma1 = rms magnitude along it.
    Eigen::Vector3d mean_dir = Eigen::Vector3d::Zero();
    double ms = 0.0;
    for (std::size_t j = k + 1 - window; j <= k; ++j) {
      mean_dir += g.direction[j];
      ms += g.magnitude[j] * g.magnitude[j];
    }
    const double sigma1_true = std::sqrt(ms / window + 0.1 * 0.1);
    worst_angle = std::max(worst_angle, angle_deg(e.n, mean_dir));
    worst_sigma1 = std::max(worst_sigma1, std::abs(e.sigma[0] - sigma1_true) / sigma1_true);
  }
  std::printf("POD on a turning force series: worst direction error %.4f deg, worst sigma1 error %.3f %%\n",
              worst_angle, 100.0 * worst_sigma1);
  EXPECT_LT(worst_angle, 1.0);
  EXPECT_LT(worst_sigma1, 0.02);
}

TEST(ContactDirection, MinorSingularValuesMeasureTheOffAxisNoise) {
  // Constant direction, noise 0.12 N along y and 0.03 N along x (the paper's sigma2, sigma3):
  // the mean squares of sigma2 and sigma3 over the run recover the noise variances within 2 %.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> gauss(0.0, 1.0);
  ContactDirectionEstimator est(ContactDirectionOptions{100});
  double s2 = 0.0, s3 = 0.0, s1 = 0.0;
  int count = 0;
  for (int k = 0; k < 200000; ++k) {
    const auto& e = est.update(Eigen::Vector3d(0.03 * gauss(rng), 0.12 * gauss(rng), -13.9));
    if (k < 100) continue;
    s1 += e.sigma[0];
    s2 += e.sigma[1] * e.sigma[1];
    s3 += e.sigma[2] * e.sigma[2];
    ++count;
  }
  std::printf("POD minor singular values: sigma1 mean %.4f N (13.9), rms sigma2 %.5f N (0.12), rms sigma3 %.5f N (0.03)\n",
              s1 / count, std::sqrt(s2 / count), std::sqrt(s3 / count));
  EXPECT_NEAR(s1 / count, 13.9, 13.9 * 0.02);
  EXPECT_NEAR(std::sqrt(s2 / count), 0.12, 0.12 * 0.02);
  EXPECT_NEAR(std::sqrt(s3 / count), 0.03, 0.03 * 0.02);
}

TEST(ContactDirection, SignPointsAlongTheForce) {
  ContactDirectionEstimator est(ContactDirectionOptions{10});
  for (int i = 0; i < 30; ++i) est.update(Eigen::Vector3d(0.0, 0.0, -15.0));
  EXPECT_NEAR(est.estimate().n.z(), -1.0, 1e-12);
  EXPECT_NEAR(est.estimate().sigma[0], 15.0, 1e-9);
  EXPECT_NEAR(est.estimate().sigma[1], 0.0, 1e-6);
  for (int i = 0; i < 30; ++i) est.update(Eigen::Vector3d(4.0, 0.0, 0.0));
  EXPECT_NEAR(est.estimate().n.x(), 1.0, 1e-12);
  EXPECT_NEAR(est.estimate().sigma[0], 4.0, 1e-9);
}

TEST(ContactDirection, NoDriftOverLongRuns) {
  // 2 million samples of large forces then a tiny one: the re-anchored sum must not drift.
  ContactDirectionEstimator est(ContactDirectionOptions{50});
  std::mt19937_64 rng(3);
  std::normal_distribution<double> gauss(0.0, 100.0);
  for (int i = 0; i < 2000000; ++i) est.update(Eigen::Vector3d(gauss(rng), gauss(rng), gauss(rng)));
  for (int i = 0; i < 50; ++i) est.update(Eigen::Vector3d(0.0, 1e-3, 0.0));
  EXPECT_NEAR(est.estimate().sigma[0], 1e-3, 1e-9);
  EXPECT_NEAR(est.estimate().n.y(), 1.0, 1e-9);
}

TEST(ContactDirection, ZeroForceKeepsPreviousDirectionAndRejectsNaN) {
  ContactDirectionEstimator est(ContactDirectionOptions{5});
  for (int i = 0; i < 5; ++i) est.update(Eigen::Vector3d(0.0, 3.0, 0.0));
  for (int i = 0; i < 5; ++i) est.update(Eigen::Vector3d::Zero());
  EXPECT_EQ(est.estimate().sigma[0], 0.0);
  EXPECT_NEAR(est.estimate().n.y(), 1.0, 1e-12);
  EXPECT_THROW(est.update(Eigen::Vector3d(std::nan(""), 0, 0)), std::invalid_argument);
  EXPECT_EQ(est.estimate().columns, 5);
  EXPECT_THROW(ContactDirectionEstimator(ContactDirectionOptions{0}), std::invalid_argument);
}
