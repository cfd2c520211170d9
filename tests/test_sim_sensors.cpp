// Simulated F/T sensor and motion capture: noise levels, bias, resolution, dropouts.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sim/sensors.h"

using namespace robus::sim;

TEST(ForceTorqueSensor, BiasNoiseAndResolution) {
  ForceTorqueSensorOptions o;
  ForceTorqueSensor ft(o);
  Wrench truth;
  truth.force = Eigen::Vector3d(1.0, -2.0, 15.0);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), sq = Eigen::Vector3d::Zero();
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    const Wrench w = ft.measure(truth);
    const Eigen::Vector3d e = w.force - truth.force;
    mean += e;
    sq += e.cwiseProduct(e);
    // Quantised to 1 mN.
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(w.force[k] * 1000.0, std::round(w.force[k] * 1000.0), 1e-6);
  }
  mean /= n;
  const Eigen::Vector3d sd = (sq / n - mean.cwiseProduct(mean)).cwiseSqrt();
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(mean[k], o.force_bias_N[k], 0.002);
    EXPECT_NEAR(sd[k], o.force_noise_N, 0.003);
  }
  ForceTorqueSensor again(o);
  EXPECT_EQ(again.measure(truth).force, ForceTorqueSensor(o).measure(truth).force);
}

TEST(MotionCapture, SubMillimetreNoiseAndOccasionalDropouts) {
  MotionCaptureOptions o;
  MotionCapture mc(o);
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();
  truth.translation() = Eigen::Vector3d(0.05, 0.15, -0.02);
  truth.linear() = Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const int n = 120 * 600;  // ten minutes
  int valid = 0, dropouts = 0;
  bool prev_valid = true;
  double sq = 0.0, ang = 0.0;
  for (int i = 0; i < n; ++i) {
    const TrackedPose p = mc.measure(truth);
    if (!p.valid) {
      dropouts += prev_valid;
      prev_valid = false;
      continue;
    }
    prev_valid = true;
    ++valid;
    sq += (p.position - truth.translation()).squaredNorm();
    ang += Eigen::AngleAxisd(p.orientation * Eigen::Quaterniond(truth.linear()).conjugate()).angle();
  }
  const double rms_mm = std::sqrt(sq / valid) * 1e3;
  const double lost = 1.0 - static_cast<double>(valid) / n;
  std::printf("tracker: rms position error %.3f mm, mean angle error %.3f deg, %d dropouts, %.2f %% lost\n",
              rms_mm, ang / valid * 57.2958, dropouts, 100 * lost);
  EXPECT_LT(rms_mm, 1.0);
  EXPECT_NEAR(rms_mm, std::sqrt(3.0) * o.position_noise_m * 1e3, 0.02);
  EXPECT_GT(dropouts, 60);   // about 0.25 per second over 600 s
  EXPECT_LT(dropouts, 250);
  EXPECT_LT(lost, 0.05);
}
