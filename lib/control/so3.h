#pragma once
// The exponential and logarithm maps of SO(3) on rotation vectors (axis * angle, rad), for the
// task-pose generator and anything else that filters orientations as 3-vectors.
#include <Eigen/Geometry>

namespace robus::control {

// R = exp([r]x): the rotation by |r| about r / |r|; the identity for |r| < 1e-12 (where the
// axis is undefined and the rotation is the identity to double precision anyway).
inline Eigen::Matrix3d exp_so3(const Eigen::Vector3d& r) {
  const double a = r.norm();
  if (a < 1e-12) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(a, r / a).toRotationMatrix();
}

// r = log(R): the rotation vector of R, angle in [0, pi] (Eigen's axis-angle conversion).
inline Eigen::Vector3d log_so3(const Eigen::Matrix3d& R) {
  const Eigen::AngleAxisd aa(R);
  return aa.angle() * aa.axis();
}

}  // namespace robus::control
