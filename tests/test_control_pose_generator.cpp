// The task-pose generator and the SO(3) maps: exp and log invert each other, and the generator
// reaches a translated and rotated target within its limits, through the anchor re-centring.
#include <gtest/gtest.h>

#include <random>

#include "control/pose_generator.h"
#include "control/so3.h"

using namespace robus;
using Eigen::Matrix3d;
using Eigen::Vector3d;

TEST(ControlSo3, ExpAndLogInvertEachOther) {
  EXPECT_EQ(control::exp_so3(Vector3d::Zero()), Matrix3d::Identity());
  EXPECT_EQ(control::log_so3(Matrix3d::Identity()), Vector3d::Zero());
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int k = 0; k < 200; ++k) {
    Vector3d r(u(rng), u(rng), u(rng));
    r *= (3.0 * std::abs(u(rng))) / r.norm();  // angles in [0, 3) rad
    const Matrix3d R = control::exp_so3(r);
    EXPECT_NEAR((R.transpose() * R - Matrix3d::Identity()).norm(), 0.0, 1e-12);
    EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
    EXPECT_TRUE(control::log_so3(R).isApprox(r, 1e-9)) << r.transpose();
    const Matrix3d Q = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    EXPECT_TRUE(control::exp_so3(control::log_so3(Q)).isApprox(Q, 1e-12));
  }
}

TEST(ControlPoseGenerator, ReachesARotatedTargetWithinItsLimits) {
  const double dt = 1e-3, v = 0.1, w = 0.5;
  control::PoseGenerator g(dt, 0.05);
  g.set_limits(v, 0.5, 20.0, w, 2.0, 40.0);
  const Vector3d p0(0.4, 0.0, 0.3);
  const Matrix3d R0 = Eigen::AngleAxisd(0.3, Vector3d::UnitX()).toRotationMatrix();
  g.seed(p0, R0, Vector3d::Zero(), Vector3d::Zero());
  EXPECT_EQ(g.position(), p0);
  EXPECT_TRUE(g.rotation().isApprox(R0, 1e-15));
  // 0.9 rad about a skew axis: far past the re-centring angle, so the anchor moves along.
  const Vector3d p1 = p0 + Vector3d(0.05, -0.02, 0.03);
  const Matrix3d R1 = R0 * Eigen::AngleAxisd(0.9, Vector3d(1, 2, -1).normalized()).toRotationMatrix();
  Vector3d p_prev = g.position();
  Matrix3d R_prev = g.rotation();
  bool done = false;
  int k = 0;
  for (; k < 20000 && !done; ++k) {
    done = g.step(p1, R1);
    // Per-axis speeds within the limits (the angular rate up to the rotation-vector's curvature).
    EXPECT_LE(((g.position() - p_prev) / dt).cwiseAbs().maxCoeff(), v * (1 + 1e-9));
    const Vector3d omega = control::log_so3(R_prev.transpose() * g.rotation()) / dt;
    EXPECT_LE(omega.norm(), std::sqrt(3.0) * w * 1.01);
    p_prev = g.position();
    R_prev = g.rotation();
  }
  ASSERT_TRUE(done);
  EXPECT_GT(k * dt, 0.9 / (std::sqrt(3.0) * w));  // no faster than the rotation limit allows
  EXPECT_EQ(g.position(), p1);                     // the translation lands exactly
  EXPECT_TRUE(g.rotation().isApprox(R1, 1e-12));
  // On target it stays there.
  EXPECT_TRUE(g.step(p1, R1));
  EXPECT_TRUE(g.rotation().isApprox(R1, 1e-12));
}
