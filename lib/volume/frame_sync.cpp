#include "volume/frame_sync.h"

#include <cctype>
#include <cmath>

#include "core/errors.h"
#include "io/session_writer.h"

namespace robus::volume {

namespace {

void count(FrameSyncResult* r, PoseStatus s) {
  switch (s) {
    case PoseStatus::kOk: break;
    case PoseStatus::kOutOfRange: ++r->out_of_range; break;
    case PoseStatus::kGap: ++r->gap; break;
    case PoseStatus::kInvalidNeighbour: ++r->invalid_neighbour; break;
  }
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

}  // namespace

nlohmann::json FrameSyncResult::to_json() const {
  return {{"frames_total", frames_total},       {"frames_valid", frames_valid},
          {"frames_excluded", frames_total - frames_valid},
          {"out_of_range", out_of_range},       {"gap", gap},
          {"invalid_neighbour", invalid_neighbour}, {"image_invalid", image_invalid}};
}

FrameSyncResult sync_session(const io::Session& s, const std::string& path, const FrameSyncOptions& options) {
  if (!s.ultrasound) throw InputError(path, "/streams/ultrasound: missing (this tool needs it)");
  if (!s.probe_pose) throw InputError(path, "/streams/probe_pose: missing (this tool needs it)");
  const auto& us = *s.ultrasound;
  const auto& pp = *s.probe_pose;
  if (us.size() == 0) throw InputError(path, "/streams/ultrasound: no frames");
  if (pp.size() == 0) throw InputError(path, "/streams/probe_pose: no poses");
  PoseSamples samples{pp.t, pp.position, pp.orientation, pp.status};
  FrameSyncResult r;
  TransformStream& stream = frames_from_session_images(us, pp, path, &r.frames);
  PoseInterpolationOptions po{options.max_gap_s};
  r.frames_total = us.size();
  for (std::size_t i = 0; i < us.size(); ++i) {
    const auto pose = interpolate_pose(samples, us.t[i] + options.time_offset_s, po);
    stream.matrix[i] = pose_matrix(pose.position * 1000.0, pose.orientation);
    stream.valid[i] = pose.status == PoseStatus::kOk;
    count(&r, pose.status);
    if (pose.status == PoseStatus::kOk) ++r.frames_valid;
  }
  return r;
}

FrameSyncResult sync_sequence(const TrackedFrames& in, const FrameSyncOptions& options) {
  FrameSyncResult r;
  r.frames = in;
  r.frames_total = in.size();
  std::vector<std::uint8_t> frame_ok(in.size(), 1);
  PoseInterpolationOptions po{options.max_gap_s};
  for (auto& [name, stream] : r.frames.transforms) {
    const auto& src = in.transforms.at(name);
    const PoseSamples samples = pose_samples_from_matrices(in.t, src.matrix, src.valid);
    for (std::size_t i = 0; i < in.size(); ++i) {
      const auto pose = interpolate_pose(samples, in.t[i] + options.time_offset_s, po);
      stream.valid[i] = pose.status == PoseStatus::kOk;
      if (pose.status == PoseStatus::kOk) stream.matrix[i] = interpolate_matrix(src.matrix, samples, pose);
      // Only streams that describe the probe's chain decide whether a frame is usable; a
      // stylus that is out of view does not exclude an image.
      const std::string lname = lower(name);
      if (lname.find("stylus") == std::string::npos && lname.find("needle") == std::string::npos &&
          pose.status != PoseStatus::kOk && frame_ok[i]) {
        frame_ok[i] = 0;
        count(&r, pose.status);
      }
    }
  }
  for (std::size_t i = 0; i < in.size(); ++i) {
    if (frame_ok[i] && !in.image_valid[i]) ++r.image_invalid;
    if (frame_ok[i] && in.image_valid[i]) ++r.frames_valid;
  }
  return r;
}

io::Session session_from_tracked(const TrackedFrames& f, const std::string& reference) {
  io::Session s;
  io::UltrasoundStream us;
  us.width = f.width;
  us.height = f.height;
  us.pixels = f.pixels;
  us.t = f.t;
  bool ok = false;
  std::optional<Eigen::Matrix4d> itp;
  for (std::size_t i = 0; i < f.size() && !itp; ++i) itp = find_transform(f, "Image", "Probe", i, &ok);
  if (!itp)
    throw InputError(f.source, "no ImageToProbe calibration (give the PLUS configuration with --plus-config)");
  set_session_calibration(*itp, &us);
  io::PoseStream pp;
  pp.frame = lower(reference);
  pp.body = "probe";
  for (std::size_t i = 0; i < f.size(); ++i) {
    bool valid = false;
    const auto m = find_transform(f, "Probe", reference, i, &valid);
    if (!m) throw InputError(f.source, "no transform chain from Probe to " + reference);
    valid = valid && (f.image_valid.empty() || f.image_valid[i]);
    pp.t.push_back(f.t[i]);
    pp.position.push_back(valid ? Eigen::Vector3d(m->col(3).head<3>() / 1000.0) : Eigen::Vector3d::Zero());
    const PoseSamples one = pose_samples_from_matrices({0.0}, {*m}, {1});
    pp.orientation.push_back(valid ? one.orientation[0] : Eigen::Quaterniond::Identity());
    pp.status.push_back(valid);
  }
  s.ultrasound = us;
  s.probe_pose = pp;
  return s;
}

void write_synced_session(const io::Session& session, const std::string& input, const FrameSyncResult& sync,
                          const nlohmann::json& frame_sync, const std::string& output, bool force,
                          std::size_t frames_per_read) {
  std::string reference = session.probe_pose->frame.empty() ? "Phantom" : session.probe_pose->frame;
  reference[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(reference[0])));
  io::Session out = session_from_tracked(sync.frames, reference);
  // The input's image stream bit for bit (its calibration, times, device times), without its
  // pixels: the frames come from the file.
  const io::UltrasoundStream& in = *session.ultrasound;
  io::UltrasoundStream& us = out.ultrasound.emplace();
  us.t = in.t;
  us.t_device = in.t_device;
  us.width = in.width;
  us.height = in.height;
  us.spacing_x_m = in.spacing_x_m;
  us.spacing_y_m = in.spacing_y_m;
  us.image_to_probe = in.image_to_probe;
  out.wrench = session.wrench;
  out.annotations = session.annotations;
  out.metadata = session.metadata;
  out.metadata["frame_sync"] = frame_sync;
  std::vector<std::size_t> all(out.ultrasound->size());
  for (std::size_t i = 0; i < all.size(); ++i) all[i] = i;
  io::write_session(output, out, force, io::frames_from_session(input, std::move(all), frames_per_read));
}

}  // namespace robus::volume
