#pragma once
// Poses at arbitrary times from a sampled pose stream: translation interpolated linearly,
// rotation by shortest-arc slerp between the two neighbouring samples. A query is refused
// (flagged, never extrapolated) when it lies outside the samples, when either neighbour is
// invalid, or when a neighbour is more than `max_gap_s` away (PLUS's rule, default 0.5 s).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

namespace robus::volume {

struct PoseInterpolationOptions {
  double max_gap_s = 0.5;  // a neighbouring sample farther than this from the query refuses it
};

enum class PoseStatus : std::uint8_t {
  kOk = 0,
  kOutOfRange = 1,       // before the first or after the last sample
  kGap = 2,              // a neighbouring sample is more than max_gap_s away
  kInvalidNeighbour = 3  // a neighbouring sample is not valid
};

struct PoseSamples {
  std::vector<double> t;                        // s, non-decreasing
  std::vector<Eigen::Vector3d> position;
  std::vector<Eigen::Quaterniond> orientation;  // unit
  std::vector<std::uint8_t> valid;
  std::size_t size() const { return t.size(); }
};

struct InterpolatedPose {
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  Eigen::Quaterniond orientation = Eigen::Quaterniond::Identity();
  PoseStatus status = PoseStatus::kOutOfRange;
  // Neighbours and weight of the later one (0 = exactly the earlier sample).
  std::size_t before = 0, after = 0;
  double alpha = 0.0;
};

InterpolatedPose interpolate_pose(const PoseSamples& samples, double t, const PoseInterpolationOptions& options = {});

std::vector<InterpolatedPose> interpolate_poses(const PoseSamples& samples, const std::vector<double>& query_t,
                                                const PoseInterpolationOptions& options = {});

// Rigid 4x4 <-> position + quaternion (the rotation of a slightly non-orthonormal matrix, as
// printed with 6 digits by trackers, is its nearest rotation).
PoseSamples pose_samples_from_matrices(const std::vector<double>& t, const std::vector<Eigen::Matrix4d>& m,
                                       const std::vector<std::uint8_t>& valid);
Eigen::Matrix4d pose_matrix(const Eigen::Vector3d& p, const Eigen::Quaterniond& q);

// Interpolated matrices: exactly the recorded matrix at a sample time, else built from the
// interpolated position and rotation.
Eigen::Matrix4d interpolate_matrix(const std::vector<Eigen::Matrix4d>& m, const PoseSamples& samples,
                                   const InterpolatedPose& pose);

const char* pose_status_name(PoseStatus s);

}  // namespace robus::volume
