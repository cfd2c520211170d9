// Hand-eye views' poses from a session (see hand_eye_session.h).
#include "vision/hand_eye_session.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include "core/errors.h"
#include "io/session.h"
#include "volume/pose_interpolation.h"

namespace robus::vision {
namespace {

std::string view_name(const std::vector<HandEyeView>& views, std::size_t i) {
  return "view " + std::to_string(i) + " (" + std::filesystem::path(views[i].image).filename().string() + ")";
}

std::string seconds(double t) {
  std::ostringstream s;
  s.precision(6);
  s << t << " s";
  return s.str();
}

volume::PoseSamples samples_of(const io::PoseStream& p) {
  volume::PoseSamples s;
  s.t = p.t;
  s.position = p.position;
  s.orientation = p.orientation;
  s.valid = p.status;
  return s;
}

Eigen::Isometry3d isometry(const Eigen::Vector3d& p, const Eigen::Quaterniond& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = q.normalized().toRotationMatrix();
  T.translation() = p;
  return T;
}

}  // namespace

void require_view_poses(const std::vector<HandEyeView>& views, const std::string& views_path) {
  for (std::size_t i = 0; i < views.size(); ++i)
    if (!views[i].pose_known)
      throw InputError(views_path, view_name(views, i) + " names a " + (views[i].t ? "time" : "sample") +
                                       ", not a pose: give --session SESSION.h5 with the robot's poses");
}

SessionPoses poses_from_session(std::vector<HandEyeView>& views, const std::string& views_path,
                                const std::string& session_path, const SessionPoseOptions& o) {
  if (!(o.max_gap_s > 0.0) || !std::isfinite(o.time_offset_s)) throw UsageError("--max-gap must be > 0, --time-offset finite");
  for (std::size_t i = 0; i < views.size(); ++i)
    if (!views[i].t && !views[i].sample)
      throw InputError(views_path, view_name(views, i) + " gives its own gripper_to_base, but the poses come from " +
                                       session_path + ": give every view a t or a sample instead");
  io::SessionRequirements req;
  req.probe_pose = true;
  req.skip_pixels = true;
  const io::Session s = io::read_session(session_path, req);
  const io::PoseStream& p = *s.probe_pose;
  if (p.size() == 0) throw InputError(session_path, "/streams/probe_pose: no samples");
  SessionPoses out;
  out.session = session_path;
  out.base_frame = p.frame;
  out.gripper_frame = p.body;
  out.t_first = p.t.front();
  out.t_last = p.t.back();
  const volume::PoseSamples samples = samples_of(p);
  volume::PoseInterpolationOptions interp;
  interp.max_gap_s = o.max_gap_s;
  const std::string where = " of " + session_path + "'s probe_pose";
  for (std::size_t i = 0; i < views.size(); ++i) {
    HandEyeView& v = views[i];
    const std::string name = view_name(views, i);
    if (v.sample) {
      const std::size_t k = *v.sample;
      if (k >= p.size())
        throw InputError(views_path, name + ": sample " + std::to_string(k) + " is past the last" + where + " (" +
                                         std::to_string(p.size()) + " samples)");
      if (!p.status[k]) throw InputError(views_path, name + ": sample " + std::to_string(k) + where + " is a dropout (status 0)");
      v.gripper_to_base = isometry(p.position[k], p.orientation[k]);
      v.pose_known = true;
      out.pose_t.push_back(p.t[k]);
      continue;
    }
    const double t = *v.t + o.time_offset_s;
    const volume::InterpolatedPose ip = volume::interpolate_pose(samples, t, interp);
    switch (ip.status) {
      case volume::PoseStatus::kOk: break;
      case volume::PoseStatus::kOutOfRange:
        throw InputError(views_path, name + ": t = " + seconds(t) + " is outside the recording" + where + " (" +
                                         seconds(out.t_first) + " .. " + seconds(out.t_last) + ")");
      case volume::PoseStatus::kGap:
        throw InputError(views_path, name + ": t = " + seconds(t) + " falls in a gap" + where + " (no sample within " +
                                         seconds(o.max_gap_s) + " on one side)");
      case volume::PoseStatus::kInvalidNeighbour:
        throw InputError(views_path, name + ": t = " + seconds(t) + " falls in a pose dropout" + where +
                                         " (a neighbouring sample has status 0)");
    }
    v.gripper_to_base = isometry(ip.position, ip.orientation);
    v.pose_known = true;
    out.pose_t.push_back(t);
  }
  return out;
}

nlohmann::json to_json(const SessionPoses& p, const SessionPoseOptions& o) {
  return {{"source", "session"},         {"session", p.session},        {"stream", p.stream},
          {"base_frame", p.base_frame},  {"gripper_frame", p.gripper_frame}, {"pose_t_s", p.pose_t},
          {"max_gap_s", o.max_gap_s},    {"time_offset_s", o.time_offset_s}};
}

}  // namespace robus::vision
