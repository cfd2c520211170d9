#include "scan/reference_trajectory.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"
#include "force/contact_direction.h"
#include "io/json_schema.h"

namespace robus::scan {

ReferenceSample ReferenceTrajectory::sample(double t, std::size_t& cursor) const {
  const std::size_t n = samples.size();
  if (n == 0) return {};
  if (t <= samples.front().t) {
    cursor = 0;
    return samples.front();
  }
  if (t >= samples.back().t) {
    cursor = n - 1;
    return samples.back();
  }
  if (cursor >= n - 1 || samples[cursor].t > t) cursor = 0;
  while (cursor + 1 < n && samples[cursor + 1].t <= t) ++cursor;
  const ReferenceSample& a = samples[cursor];
  const ReferenceSample& b = samples[cursor + 1];
  const double s = (t - a.t) / (b.t - a.t);
  ReferenceSample r = a;
  r.t = t;
  r.position = a.position + s * (b.position - a.position);
  r.orientation = a.orientation.slerp(s, b.orientation);
  r.force_N = a.force_N + s * (b.force_N - a.force_N);
  const Eigen::Vector3d nn = a.normal + s * (b.normal - a.normal);
  if (nn.norm() > 1e-9) r.normal = nn.normalized();
  return r;
}

namespace {
Eigen::Vector3d vec3(const nlohmann::json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }
}  // namespace

ReferenceTrajectory read_path_reference(const std::string& path, double force_cap_N, int* saturated) {
  const nlohmann::json doc = io::read_json_file(path);
  io::validate_input_json(doc, "path", path);
  ReferenceTrajectory ref;
  ref.source = "path";
  ref.input = path;
  int clipped = 0, max_leg = 0;
  const auto& wps = doc.at("waypoints");
  ref.samples.reserve(wps.size());
  for (std::size_t i = 0; i < wps.size(); ++i) {
    const auto& w = wps[i];
    const std::string where = "waypoint " + std::to_string(i);
    ReferenceSample s;
    s.t = w.at("t_s").get<double>();
    s.position = vec3(w.at("position_m"));
    const auto& q = w.at("orientation_wxyz");
    s.orientation = Eigen::Quaterniond(q[0].get<double>(), q[1].get<double>(), q[2].get<double>(), q[3].get<double>());
    s.force_N = w.at("force_N").get<double>();
    s.leg = w.value("leg", 0);
    if (!std::isfinite(s.t) || !s.position.allFinite() || !s.orientation.coeffs().allFinite() || !std::isfinite(s.force_N))
      throw InputError(path, where + " has a non-finite value");
    if (std::abs(s.orientation.norm() - 1.0) > 1e-3)
      throw InputError(path, where + " orientation is not a unit quaternion (norm " + std::to_string(s.orientation.norm()) + ")");
    s.orientation.normalize();
    if (!ref.samples.empty() && !(s.t > ref.samples.back().t))
      throw InputError(path, where + " time " + std::to_string(s.t) + " s does not increase");
    if (s.force_N > force_cap_N) {
      s.force_N = force_cap_N;
      ++clipped;
    }
    // The probe presses along -z of its own frame (z points toward its tail).
    s.normal = -(s.orientation * Eigen::Vector3d::UnitZ());
    s.contact = true;
    max_leg = std::max(max_leg, s.leg);
    ref.samples.push_back(s);
  }
  // Start the clock at the first waypoint.
  const double t0 = ref.samples.front().t;
  for (auto& s : ref.samples) s.t -= t0;
  ref.legs = max_leg + 1;
  if (saturated) *saturated = clipped;
  return ref;
}

ReferenceTrajectory session_reference(const io::Session& session, const std::string& path, const ReplayOptions& o) {
  if (!session.probe_pose || !session.wrench) throw InputError(path, "replay needs the probe_pose and wrench streams");
  const auto& pose = *session.probe_pose;
  const auto& wrench = *session.wrench;
  if (pose.frame != wrench.frame)
    throw InputError(path, "probe_pose is in frame '" + pose.frame + "' but wrench in '" + wrench.frame + "'");
  if (wrench.size() < 2) throw InputError(path, "the wrench stream has fewer than 2 samples");

  // Streaming POD over the expert's force, the estimate taken at every valid pose sample.
  force::ContactDirectionEstimator pod(force::ContactDirectionOptions{o.pod_window});
  ReferenceTrajectory ref;
  ref.source = "replay";
  ref.input = path;
  ref.samples.reserve(pose.size());
  std::size_t k = 0;
  bool contact = false;
  Eigen::Vector3d force = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < pose.size(); ++i) {
    while (k < wrench.size() && wrench.t[k] <= pose.t[i]) {
      force = wrench.force[k];
      if (!force.allFinite()) throw InputError(path, "wrench sample " + std::to_string(k) + " is not finite");
      pod.update(force);
      ++k;
    }
    if (!pose.status[i]) continue;  // tracker dropout: interpolate across it
    ReferenceSample s;
    s.t = pose.t[i];
    s.position = pose.position[i];
    s.orientation = pose.orientation[i].normalized();
    if (!s.position.allFinite() || !s.orientation.coeffs().allFinite())
      throw InputError(path, "probe_pose sample " + std::to_string(i) + " is not finite");
    if (!ref.samples.empty() && !(s.t > ref.samples.back().t)) continue;
    const double magnitude = force.norm();
    contact = contact ? magnitude > o.contact_off_N : magnitude > o.contact_on_N;
    if (pod.estimate().columns > 0 && pod.estimate().sigma[0] > 1e-6) normal = pod.estimate().n;
    // The probe can only push along its own axis give or take a cone: a POD direction outside
    // it (friction while the expert slides dominates a light push) falls back to the axis.
    const Eigen::Vector3d axis = -(s.orientation * Eigen::Vector3d::UnitZ());
    s.normal = normal.norm() > 0.5 && normal.dot(axis) >= std::cos(o.max_normal_deviation_rad) ? normal : axis;
    s.force_N = contact ? std::max(0.0, force.dot(s.normal)) : 0.0;
    s.contact = contact;
    ref.samples.push_back(s);
  }
  if (ref.samples.size() < 2) throw InputError(path, "the probe_pose stream has fewer than 2 valid samples");
  // The tracker's noise would be commanded as motion: smooth the poses (Gaussian in time;
  // quaternions averaged with their signs aligned to the centre sample).
  if (o.pose_smoothing_s > 0.0) {
    const double sigma = o.pose_smoothing_s;
    std::vector<Eigen::Vector3d> pos(ref.samples.size());
    std::vector<Eigen::Quaterniond> rot(ref.samples.size());
    std::size_t lo = 0;
    for (std::size_t i = 0; i < ref.samples.size(); ++i) {
      const double ti = ref.samples[i].t;
      while (ti - ref.samples[lo].t > 3.0 * sigma) ++lo;
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      Eigen::Vector4d q = Eigen::Vector4d::Zero();
      double wsum = 0.0;
      const Eigen::Vector4d qi = ref.samples[i].orientation.coeffs();
      for (std::size_t j = lo; j < ref.samples.size() && ref.samples[j].t - ti <= 3.0 * sigma; ++j) {
        const double d = (ref.samples[j].t - ti) / sigma;
        const double w = std::exp(-0.5 * d * d);
        p += w * ref.samples[j].position;
        const Eigen::Vector4d qj = ref.samples[j].orientation.coeffs();
        q += w * (qj.dot(qi) < 0 ? Eigen::Vector4d(-qj) : qj);
        wsum += w;
      }
      pos[i] = p / wsum;
      rot[i].coeffs() = q.normalized();
    }
    for (std::size_t i = 0; i < ref.samples.size(); ++i) {
      ref.samples[i].position = pos[i];
      ref.samples[i].orientation = rot[i];
    }
  }
  // Number the contact episodes as legs.
  int leg = 0;
  for (std::size_t i = 1; i < ref.samples.size(); ++i) {
    if (ref.samples[i].contact && !ref.samples[i - 1].contact) ++leg;
    ref.samples[i].leg = leg;
  }
  ref.legs = leg + 1;
  const double t0 = ref.samples.front().t;
  for (auto& s : ref.samples) s.t -= t0;
  return ref;
}

}  // namespace robus::scan
