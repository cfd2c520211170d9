#include "force/contact_direction.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <cmath>
#include <stdexcept>

namespace robus::force {

ContactDirectionEstimator::ContactDirectionEstimator(const ContactDirectionOptions& options)
    : window_(options.window) {
  if (window_ < 1) throw std::invalid_argument("POD window must be at least 1 sample");
  ring_.assign(static_cast<std::size_t>(window_), Eigen::Vector3d::Zero());
}

void ContactDirectionEstimator::reset() {
  head_ = 0;
  count_ = 0;
  gram_.setZero();
  sum_.setZero();
  fresh_gram_.setZero();
  fresh_sum_.setZero();
  fresh_count_ = 0;
  estimate_ = ContactDirectionEstimate{};
}

const ContactDirectionEstimate& ContactDirectionEstimator::update(const Eigen::Vector3d& f) {
  if (!f.allFinite()) throw std::invalid_argument("non-finite force sample");
  const Eigen::Matrix3d outer = f * f.transpose();
  if (count_ == window_) {
    const Eigen::Vector3d& oldest = ring_[static_cast<std::size_t>(head_)];
    gram_ -= oldest * oldest.transpose();
    sum_ -= oldest;
    ring_[static_cast<std::size_t>(head_)] = f;
    head_ = (head_ + 1) % window_;
  } else {
    ring_[static_cast<std::size_t>((head_ + count_) % window_)] = f;
    ++count_;
  }
  gram_ += outer;
  sum_ += f;
  fresh_gram_ += outer;
  fresh_sum_ += f;
  if (++fresh_count_ == window_) {
    // The fresh accumulators now hold exactly the current window: re-anchor on them.
    gram_ = fresh_gram_;
    sum_ = fresh_sum_;
    fresh_gram_.setZero();
    fresh_sum_.setZero();
    fresh_count_ = 0;
  }
  solve();
  return estimate_;
}

void ContactDirectionEstimator::solve() {
  // Fixed-size 3x3 solver: no heap allocation.
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(gram_, Eigen::ComputeEigenvectors);
  const Eigen::Vector3d& lambda = eig.eigenvalues();  // increasing
  const double inv_m = 1.0 / static_cast<double>(count_);
  for (int i = 0; i < 3; ++i)
    estimate_.sigma[i] = i < count_ ? std::sqrt(std::max(0.0, lambda[2 - i]) * inv_m) : 0.0;
  estimate_.columns = count_;
  if (estimate_.sigma[0] > 0.0) {
    Eigen::Vector3d n = eig.eigenvectors().col(2);
    const double along = n.dot(sum_);
    // Sign: the force points along +n. A window whose forces cancel exactly keeps the sign
    // closest to the previous estimate.
    if (along < 0.0 || (along == 0.0 && n.dot(estimate_.n) < 0.0)) n = -n;
    estimate_.n = n.normalized();
  }
}

ContactDirectionEstimate snapshot_pod(const Eigen::Matrix3Xd& snapshot,
                                      const Eigen::Vector3d& previous_n) {
  ContactDirectionEstimate e;
  e.n = previous_n;
  e.columns = static_cast<int>(snapshot.cols());
  if (snapshot.cols() == 0) return e;
  Eigen::JacobiSVD<Eigen::Matrix3Xd> svd(snapshot, Eigen::ComputeThinU);
  const double scale = 1.0 / std::sqrt(static_cast<double>(snapshot.cols()));
  const Eigen::VectorXd sv = svd.singularValues();
  for (int i = 0; i < 3; ++i) e.sigma[i] = i < sv.size() ? sv[i] * scale : 0.0;
  if (e.sigma[0] > 0.0) {
    Eigen::Vector3d n = svd.matrixU().col(0);
    const double along = n.dot(snapshot.rowwise().sum());
    if (along < 0.0 || (along == 0.0 && n.dot(previous_n) < 0.0)) n = -n;
    e.n = n.normalized();
  }
  return e;
}

}  // namespace robus::force
