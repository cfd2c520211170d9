#include "sim/sensors.h"

#include <cmath>

namespace robus::sim {

ForceTorqueSensor::ForceTorqueSensor(const ForceTorqueSensorOptions& options)
    : o_(options), rng_(options.seed) {}

Wrench ForceTorqueSensor::measure(const Wrench& truth) {
  Wrench w;
  for (int i = 0; i < 3; ++i) {
    const double f = truth.force[i] + o_.force_bias_N[i] + o_.force_noise_N * gauss_(rng_);
    const double t = truth.torque[i] + o_.torque_bias_Nm[i] + o_.torque_noise_Nm * gauss_(rng_);
    w.force[i] = std::round(f * o_.counts_per_N) / o_.counts_per_N;
    w.torque[i] = std::round(t * o_.counts_per_Nm) / o_.counts_per_Nm;
  }
  return w;
}

MotionCapture::MotionCapture(const MotionCaptureOptions& options) : o_(options), rng_(options.seed) {}

TrackedPose MotionCapture::measure(const Eigen::Isometry3d& truth) {
  TrackedPose p;
  // Dropouts: start with probability rate/fs per sample, last a geometric number of samples.
  if (dropout_left_ == 0 && uniform_(rng_) < o_.dropout_rate_hz / o_.rate_hz) {
    const double mean_samples = std::max(1.0, o_.dropout_mean_s * o_.rate_hz);
    dropout_left_ = 1 + static_cast<int>(-std::log(1.0 - uniform_(rng_)) * (mean_samples - 1.0));
  }
  // Draw the noise every sample so a dropout does not shift the rest of the stream.
  const Eigen::Vector3d dp(gauss_(rng_), gauss_(rng_), gauss_(rng_));
  const Eigen::Vector3d dr(gauss_(rng_), gauss_(rng_), gauss_(rng_));
  if (dropout_left_ > 0) {
    --dropout_left_;
    return p;  // invalid sample
  }
  p.position = truth.translation() + o_.position_noise_m * dp;
  const Eigen::Vector3d rot = o_.orientation_noise_rad * dr;
  p.orientation = Eigen::Quaterniond(Eigen::AngleAxisd(rot.norm(), rot.norm() > 0 ? rot.normalized() : Eigen::Vector3d::UnitX())) *
                  Eigen::Quaterniond(truth.linear());
  p.orientation.normalize();
  p.valid = true;
  return p;
}

}  // namespace robus::sim
