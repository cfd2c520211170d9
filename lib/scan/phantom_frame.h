#pragma once
// The phantom (patient) frame, in which references, recordings and statistics are written, and
// the robot base frame, in which the controller works.
#include <Eigen/Geometry>

namespace robus::scan {

// The phantom frame and the robot base frame: base_from_phantom B, its inverse P and rotations
// (computed once, so that every use multiplies the same matrices).
struct PhantomFrame {
  explicit PhantomFrame(const Eigen::Isometry3d& base_from_phantom)
      : B(base_from_phantom), R_bp(B.linear()), R_pb(R_bp.transpose()), P(B.inverse()) {}
  Eigen::Isometry3d B;        // phantom -> base
  Eigen::Matrix3d R_bp, R_pb;  // rotation of B and its transpose
  Eigen::Isometry3d P;        // base -> phantom
};

}  // namespace robus::scan
