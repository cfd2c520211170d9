#include "volume/pose_interpolation.h"

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

namespace robus::volume {

InterpolatedPose interpolate_pose(const PoseSamples& s, double t, const PoseInterpolationOptions& options) {
  InterpolatedPose out;
  const std::size_t n = s.size();
  if (n == 0 || !std::isfinite(t) || t < s.t.front() || t > s.t.back()) return out;
  // First sample strictly after t; the earlier neighbour is the one before it.
  std::size_t after = static_cast<std::size_t>(std::upper_bound(s.t.begin(), s.t.end(), t) - s.t.begin());
  std::size_t before = after - 1;  // after >= 1 because t >= t.front()
  if (s.t[before] == t || after == n) {
    // Exactly at a sample (for repeated timestamps, the last of them).
    out.before = out.after = before;
    out.alpha = 0.0;
    if (!s.valid[before]) { out.status = PoseStatus::kInvalidNeighbour; return out; }
    out.position = s.position[before];
    out.orientation = s.orientation[before];
    out.status = PoseStatus::kOk;
    return out;
  }
  out.before = before;
  out.after = after;
  if (!s.valid[before] || !s.valid[after]) { out.status = PoseStatus::kInvalidNeighbour; return out; }
  if (t - s.t[before] > options.max_gap_s || s.t[after] - t > options.max_gap_s) {
    out.status = PoseStatus::kGap;
    return out;
  }
  const double alpha = (t - s.t[before]) / (s.t[after] - s.t[before]);
  out.alpha = alpha;
  out.position = (1.0 - alpha) * s.position[before] + alpha * s.position[after];
  Eigen::Quaterniond qa = s.orientation[before], qb = s.orientation[after];
  if (qa.dot(qb) < 0) qb.coeffs() = -qb.coeffs();  // shortest arc
  out.orientation = qa.slerp(alpha, qb).normalized();
  out.status = PoseStatus::kOk;
  return out;
}

std::vector<InterpolatedPose> interpolate_poses(const PoseSamples& s, const std::vector<double>& q,
                                                const PoseInterpolationOptions& options) {
  std::vector<InterpolatedPose> out;
  out.reserve(q.size());
  for (double t : q) out.push_back(interpolate_pose(s, t, options));
  return out;
}

PoseSamples pose_samples_from_matrices(const std::vector<double>& t, const std::vector<Eigen::Matrix4d>& m,
                                       const std::vector<std::uint8_t>& valid) {
  PoseSamples s;
  s.t = t;
  s.valid = valid;
  s.position.resize(m.size());
  s.orientation.resize(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) {
    s.position[i] = m[i].col(3).head<3>();
    // Nearest rotation (polar decomposition by SVD): robust to 6-digit matrices.
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(m[i].topLeftCorner<3, 3>(), Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d r = svd.matrixU() * svd.matrixV().transpose();
    if (r.determinant() < 0) {
      Eigen::Matrix3d u = svd.matrixU();
      u.col(2) *= -1;
      r = u * svd.matrixV().transpose();
    }
    s.orientation[i] = Eigen::Quaterniond(r).normalized();
  }
  return s;
}

Eigen::Matrix4d pose_matrix(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() = q.toRotationMatrix();
  m.col(3).head<3>() = p;
  return m;
}

Eigen::Matrix4d interpolate_matrix(const std::vector<Eigen::Matrix4d>& m, const PoseSamples& s,
                                   const InterpolatedPose& pose) {
  (void)s;
  if (pose.before == pose.after || pose.alpha == 0.0) return m[pose.before];
  return pose_matrix(pose.position, pose.orientation);
}

const char* pose_status_name(PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk: return "ok";
    case PoseStatus::kOutOfRange: return "out_of_range";
    case PoseStatus::kGap: return "gap";
    case PoseStatus::kInvalidNeighbour: return "invalid_neighbour";
  }
  return "unknown";
}

}  // namespace robus::volume
