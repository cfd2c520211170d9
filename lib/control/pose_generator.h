#pragma once
// Jerk-limited generator of a commanded task pose (position and orientation), one cycle at a
// time, for the scan runner's motion commands.
//
// Position: a JerkLimitedFilter<3> in the base frame. Orientation: a JerkLimitedFilter<3> on a
// rotation vector r about an anchor orientation A, the commanded rotation being A exp(r) and
// the filter's target log(A^T R_target). The limits of the filter are limits on the rate of r,
// which equals the angular rate only for small |r|; so whenever |r| grows past the re-centring
// angle the anchor moves along (A := A exp(r), r := 0, the filter's velocity and acceleration
// rotated into the new anchor's frame) and the rotation-vector rates stay the angular rates.
//
// Fixed-size state only: step() allocates nothing (for the 1 kHz cycle).
#include <Eigen/Geometry>

#include "control/trajectory_generator.h"

namespace robus::control {

class PoseGenerator {
 public:
  // dt: cycle time (s). recenter_rad: |r| above which the anchor is moved along (the smaller,
  // the closer the rotation-vector rates stay to the angular rates, at the cost of more often
  // re-planning the rotation filter from a rotated state).
  explicit PoseGenerator(double dt, double recenter_rad = 0.05);

  // Limits of translation (m/s, m/s^2, m/s^3) and rotation (rad/s, rad/s^2, rad/s^3), the same
  // on every axis.
  void set_limits(double v, double a, double j, double w, double wa, double wj);
  // Start from pose (p, R) moving at (v, w) (base frame), zero acceleration.
  void seed(const Eigen::Vector3d& p, const Eigen::Matrix3d& R, const Eigen::Vector3d& v, const Eigen::Vector3d& w);
  // One cycle toward the stationary target; true when both position and orientation are on it.
  bool step(const Eigen::Vector3d& target_p, const Eigen::Matrix3d& target_R);

  Eigen::Vector3d position() const { return trans_.position(); }
  Eigen::Matrix3d rotation() const;

 private:
  JerkLimitedFilter<3> trans_, rot_;
  Eigen::Matrix3d anchor_ = Eigen::Matrix3d::Identity();
  double recenter_rad_;
};

}  // namespace robus::control
