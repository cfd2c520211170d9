#pragma once
// Simulated measurement devices, each seeded and deterministic:
// - ForceTorqueSensor: a wrist F/T sensor at 1 kHz with a constant bias, white noise and
//   the counts quantisation of an ATI-style transducer.
// - MotionCapture: an optical tracker at 120 Hz with sub-millimetre position noise, small
//   orientation noise and occasional dropouts (bursts of missing samples).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <random>

namespace robus::sim {

struct ForceTorqueSensorOptions {
  double rate_hz = 1000.0;
  Eigen::Vector3d force_bias_N{0.35, -0.22, 0.60};
  Eigen::Vector3d torque_bias_Nm{0.012, 0.008, -0.005};
  double force_noise_N = 0.04;       // standard deviation per axis
  double torque_noise_Nm = 0.0015;
  double counts_per_N = 1000000.0 / 1000.0;   // resolution: 1 mN
  double counts_per_Nm = 1000000.0 / 1000.0;
  std::uint64_t seed = 1;
};

struct Wrench {
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d torque = Eigen::Vector3d::Zero();
};

class ForceTorqueSensor {
 public:
  explicit ForceTorqueSensor(const ForceTorqueSensorOptions& options = {});
  // Reading for the true wrench (in the sensor frame): true + bias + noise, quantised.
  Wrench measure(const Wrench& truth);
  const ForceTorqueSensorOptions& options() const { return o_; }

 private:
  ForceTorqueSensorOptions o_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
};

struct MotionCaptureOptions {
  double rate_hz = 120.0;
  double position_noise_m = 0.0002;       // standard deviation per axis
  double orientation_noise_rad = 0.0015;  // ~0.09 degree
  double dropout_rate_hz = 0.25;          // mean rate at which dropouts begin
  double dropout_mean_s = 0.08;           // mean duration of a dropout
  std::uint64_t seed = 2;
};

struct TrackedPose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  bool valid = false;
};

class MotionCapture {
 public:
  explicit MotionCapture(const MotionCaptureOptions& options = {});
  // One tracker sample (call at rate_hz) of the true pose.
  TrackedPose measure(const Eigen::Isometry3d& truth);
  const MotionCaptureOptions& options() const { return o_; }

 private:
  MotionCaptureOptions o_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> gauss_{0.0, 1.0};
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  int dropout_left_ = 0;
};

}  // namespace robus::sim
