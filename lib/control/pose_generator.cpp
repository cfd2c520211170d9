#include "control/pose_generator.h"

#include "control/so3.h"

namespace robus::control {

using Eigen::Matrix3d;
using Eigen::Vector3d;

PoseGenerator::PoseGenerator(double dt, double recenter_rad) : trans_(dt), rot_(dt), recenter_rad_(recenter_rad) {}

void PoseGenerator::set_limits(double v, double a, double j, double w, double wa, double wj) {
  trans_.set_limits(Vector3d::Constant(v), Vector3d::Constant(a), Vector3d::Constant(j));
  rot_.set_limits(Vector3d::Constant(w), Vector3d::Constant(wa), Vector3d::Constant(wj));
}

void PoseGenerator::seed(const Vector3d& p, const Matrix3d& R, const Vector3d& v, const Vector3d& w) {
  anchor_ = R;
  trans_.reset(p, v);
  rot_.reset(Vector3d::Zero(), anchor_.transpose() * w);
}

bool PoseGenerator::step(const Vector3d& target_p, const Matrix3d& target_R) {
  const auto rt = trans_.update(target_p);
  const auto rr = rot_.update(log_so3(anchor_.transpose() * target_R));
  const Vector3d r = rot_.position();
  if (r.norm() > recenter_rad_) {
    const Matrix3d E = exp_so3(r);
    anchor_ = anchor_ * E;
    rot_.reset(Vector3d::Zero(), E.transpose() * rot_.velocity(), E.transpose() * rot_.acceleration());
  }
  return rt == OtgResult::kFinished && rr == OtgResult::kFinished;
}

Matrix3d PoseGenerator::rotation() const { return anchor_ * exp_so3(rot_.position()); }

}  // namespace robus::control
