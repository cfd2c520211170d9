#pragma once
// Streaming estimate of the direction along which contact force is controlled (the paper's
// "Recording Human Expert Strategies"): the proper orthogonal decomposition of a snapshot
// matrix S = [f_{k+1-n} ... f_k] (3 x m, m = min(k, n)) of the last n force samples.
//
// The left singular vectors and singular values of S are those of the 3x3 Gram matrix
// S S^T = sum f f^T, so the estimator keeps that sum over a ring buffer: each update adds the
// newest outer product and subtracts the one leaving the window, then solves a 3x3 symmetric
// eigenproblem. That is O(1) per sample and allocates nothing after construction, which is
// what the 1 kHz replay controller needs. To stop the running sum from drifting it is replaced
// every n samples by a sum accumulated from scratch over exactly the current window.
#include <Eigen/Core>
#include <vector>

namespace robus::force {

struct ContactDirectionOptions {
  // Number of columns n of the snapshot matrix (samples in the window).
  int window = 100;
};

struct ContactDirectionEstimate {
  // Unit contact direction: the first left singular vector, signed so that the mean force of
  // the window points along +n. With an all-zero window it keeps the previous direction
  // (+z before any force was seen).
  Eigen::Vector3d n = Eigen::Vector3d::UnitZ();
  // Singular values of S, decreasing, normalised by 1/sqrt(m) (N). With m < 3 columns the
  // trailing ones are exactly 0. Going through the Gram matrix resolves singular values down
  // to about 1e-7 of sigma1 (the square root of the double precision), 2 uN at 20 N.
  Eigen::Vector3d sigma = Eigen::Vector3d::Zero();
  // Number of columns m of S for this estimate.
  int columns = 0;
};

class ContactDirectionEstimator {
 public:
  explicit ContactDirectionEstimator(const ContactDirectionOptions& options = {});

  // Add the newest force sample f_k (N) and return the estimate for S at step k.
  // Non-finite samples are rejected with std::invalid_argument and leave the state unchanged.
  const ContactDirectionEstimate& update(const Eigen::Vector3d& force);
  const ContactDirectionEstimate& estimate() const { return estimate_; }
  void reset();
  int window() const { return window_; }

 private:
  void solve();

  int window_;
  std::vector<Eigen::Vector3d> ring_;  // the last `window_` samples
  int head_ = 0;                       // index of the oldest sample once the ring is full
  int count_ = 0;                      // samples in the window (m)
  Eigen::Matrix3d gram_ = Eigen::Matrix3d::Zero();   // sum f f^T over the window
  Eigen::Vector3d sum_ = Eigen::Vector3d::Zero();    // sum f over the window
  Eigen::Matrix3d fresh_gram_ = Eigen::Matrix3d::Zero();  // since the last re-anchoring
  Eigen::Vector3d fresh_sum_ = Eigen::Vector3d::Zero();
  int fresh_count_ = 0;
  ContactDirectionEstimate estimate_;
};

// Reference implementation: SVD of the snapshot matrix (columns = samples), for tests and
// for checking the streaming estimator. Same sign and normalisation conventions.
ContactDirectionEstimate snapshot_pod(const Eigen::Matrix3Xd& snapshot,
                                      const Eigen::Vector3d& previous_n = Eigen::Vector3d::UnitZ());

}  // namespace robus::force
