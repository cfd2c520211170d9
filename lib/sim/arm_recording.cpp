// A simulated arm recording through given poses (see arm_recording.h).
#include "sim/arm_recording.h"

#include <cmath>

#include "core/errors.h"

namespace robus::sim {
namespace {

struct Pose {
  Eigen::Vector3d p;
  Eigen::Quaterniond q;
};

Pose blend(const Pose& a, const Pose& b, double s) { return {a.p + s * (b.p - a.p), a.q.slerp(s, b.q).normalized()}; }

// The passes' ends: pose i's pass runs from a[i] to b[i], its middle the pose itself.
void pass_ends(const std::vector<Eigen::Isometry3d>& poses, const ArmRecordingOptions& o, std::vector<Pose>& a,
               std::vector<Pose>& b) {
  constexpr double kPi = 3.14159265358979323846;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const Eigen::Quaterniond q(poses[i].linear());
    const double phase = 0.7 * static_cast<double>(i);  // a different direction for each pass
    const Eigen::Vector3d dp = o.pass_m * Eigen::Vector3d(std::cos(phase), std::sin(phase), 0.5).normalized();
    const Eigen::Quaterniond w(Eigen::AngleAxisd(o.pass_deg * kPi / 180.0, Eigen::Vector3d(0.3, 1.0, -0.2).normalized()));
    a.push_back({poses[i].translation() - dp, (q * w.inverse()).normalized()});
    b.push_back({poses[i].translation() + dp, (q * w).normalized()});
  }
}

}  // namespace

ArmRecording record_arm_through(const std::vector<Eigen::Isometry3d>& poses, const ArmRecordingOptions& o) {
  if (poses.empty()) throw UsageError("arm recording: no poses");
  if (!(o.rate_hz > 0.0) || !(o.pass_half_s > 0.0) || !(o.spacing_s > 2.0 * o.pass_half_s) || !(o.start_s > o.pass_half_s) ||
      !(o.offset_s >= 0.0 && o.offset_s * o.rate_hz < 1.0) || !(o.tail_s > o.pass_half_s))
    throw UsageError("arm recording: nonsensical timing options");
  std::vector<Pose> a, b;
  pass_ends(poses, o, a, b);
  ArmRecording out;
  const std::size_t n = poses.size();
  for (std::size_t i = 0; i < n; ++i) out.view_t.push_back(o.start_s + o.spacing_s * static_cast<double>(i) + o.offset_s);
  const double h = o.pass_half_s;
  auto at = [&](double t) {
    if (t <= out.view_t[0] - h) return a[0];
    for (std::size_t i = 0; i < n; ++i) {
      const double t0 = out.view_t[i] - h, t1 = out.view_t[i] + h;
      if (t <= t1) return blend(a[i], b[i], (t - t0) / (t1 - t0));
      if (i + 1 < n && t < out.view_t[i + 1] - h) return blend(b[i], a[i + 1], (t - t1) / (out.view_t[i + 1] - h - t1));
    }
    return b[n - 1];
  };
  io::PoseStream p;
  p.frame = o.frame;
  p.body = o.body;
  const double end = out.view_t.back() + o.tail_s;
  for (long k = 0; static_cast<double>(k) / o.rate_hz <= end; ++k) {
    const double t = static_cast<double>(k) / o.rate_hz;
    const Pose x = at(t);
    p.t.push_back(t);
    p.position.push_back(x.p);
    p.orientation.push_back(x.q);
    p.status.push_back(1);
  }
  out.session.probe_pose = std::move(p);
  return out;
}

}  // namespace robus::sim
