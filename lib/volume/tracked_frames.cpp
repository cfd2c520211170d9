#include "volume/tracked_frames.h"

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <deque>
#include <set>
#include <sstream>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "io/image_file.h"
#include "volume/pose_interpolation.h"

namespace robus::volume {

namespace {

std::string frame_key(std::size_t i, const std::string& name) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "Seq_Frame%04zu_", i);
  return buf + name;
}

std::string matrix_text(const Eigen::Matrix4d& m) {
  std::ostringstream os;
  os.precision(10);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) os << (r || c ? " " : "") << m(r, c);
  return os.str();
}

std::string capitalise(std::string s) {
  if (!s.empty()) s[0] = static_cast<char>(std::toupper(static_cast<unsigned char>(s[0])));
  return s;
}

void flip_frames(TrackedFrames* f, bool flip_x, bool flip_y) {
  const int w = f->width, h = f->height;
  for (std::size_t i = 0; i < f->size(); ++i) {
    std::uint8_t* p = f->pixels.data() + i * static_cast<std::size_t>(w) * h;
    if (flip_x)
      for (int r = 0; r < h; ++r) std::reverse(p + static_cast<std::size_t>(r) * w, p + static_cast<std::size_t>(r + 1) * w);
    if (flip_y)
      for (int r = 0; r < h / 2; ++r)
        std::swap_ranges(p + static_cast<std::size_t>(r) * w, p + static_cast<std::size_t>(r + 1) * w,
                         p + static_cast<std::size_t>(h - 1 - r) * w);
  }
}

}  // namespace

bool split_transform_name(const std::string& name, std::string* from, std::string* to) {
  for (std::size_t i = 1; i + 2 < name.size(); ++i) {
    if (name[i] == 'T' && name[i + 1] == 'o' && std::isupper(static_cast<unsigned char>(name[i + 2]))) {
      *from = name.substr(0, i);
      *to = name.substr(i + 2);
      return true;
    }
  }
  return false;
}

std::string transform_problem(const Eigen::Matrix4d& m) {
  if (!m.allFinite()) return "matrix has non-finite entries";
  if (std::abs(m(3, 0)) > 1e-9 || std::abs(m(3, 1)) > 1e-9 || std::abs(m(3, 2)) > 1e-9 || std::abs(m(3, 3) - 1) > 1e-9)
    return "matrix bottom row is not 0 0 0 1";
  const double det = m.topLeftCorner<3, 3>().determinant();
  const double scale = m.topLeftCorner<3, 3>().cwiseAbs().maxCoeff();
  if (!(std::abs(det) > 1e-12 * std::max(1.0, scale * scale * scale)) || scale == 0)
    return "matrix is not invertible (determinant " + std::to_string(det) + ")";
  return "";
}

TrackedFrames read_plus_sequence(const std::string& path) {
  return plus_sequence_from_image(io::read_image_file(path), path);
}

TrackedFrames plus_sequence_from_image(const io::ImageFile& im, const std::string& path) {
  TrackedFrames f;
  f.source = path;
  f.width = im.size[0];
  f.height = im.size[1];
  const std::size_t n = static_cast<std::size_t>(im.size[2]);
  f.pixels = im.voxels;
  f.t.assign(n, std::nan(""));
  f.image_valid.assign(n, 1);
  std::map<std::string, std::vector<std::string>> status_text;
  for (const auto& [key, value] : im.fields) {
    if (key.rfind("Seq_Frame", 0) != 0) continue;
    const auto us = key.find('_', 9);
    if (us == std::string::npos || us == 9) throw InputError(path, key + ": malformed per-frame field name");
    const std::string digits = key.substr(9, us - 9);
    if (digits.find_first_not_of("0123456789") != std::string::npos)
      throw InputError(path, key + ": malformed per-frame field name");
    // More digits than any frame count has: beyond DimSize (and beyond what stoul converts).
    if (digits.size() > 9)
      throw InputError(path, key + ": frame number beyond the " + std::to_string(n) + " frames of DimSize");
    const std::size_t i = std::stoul(digits);
    if (i >= n) throw InputError(path, key + ": frame " + std::to_string(i) + " beyond the " + std::to_string(n) + " frames of DimSize");
    const std::string name = key.substr(us + 1);
    if (name == "Timestamp") {
      char* end = nullptr;
      const double t = std::strtod(value.c_str(), &end);
      if (end == value.c_str() || !std::isfinite(t)) throw InputError(path, key + ": '" + value + "' is not a time");
      f.t[i] = t;
    } else if (name == "ImageStatus") {
      f.image_valid[i] = value == "OK";
    } else if (name.size() > 15 && name.compare(name.size() - 15, 15, "TransformStatus") == 0) {
      auto& s = status_text[name.substr(0, name.size() - 15)];
      s.resize(n);
      s[i] = value;
    } else if (name.size() > 9 && name.compare(name.size() - 9, 9, "Transform") == 0) {
      const std::string tname = name.substr(0, name.size() - 9);
      std::string from, to;
      if (!split_transform_name(tname, &from, &to)) continue;  // not a From-To transform
      std::istringstream is(value);
      std::vector<double> v;
      std::string tok;
      while (is >> tok) {
        char* end = nullptr;
        const double x = std::strtod(tok.c_str(), &end);
        if (end == tok.c_str() || *end != '\0') throw InputError(path, key + ": '" + tok + "' is not a number");
        v.push_back(x);
      }
      if (v.size() != 16) throw InputError(path, key + ": expected 16 numbers (a 4x4 matrix), found " + std::to_string(v.size()));
      auto& s = f.transforms[tname];
      if (s.matrix.empty()) {
        s.matrix.assign(n, Eigen::Matrix4d::Identity());
        s.valid.assign(n, 0);
      }
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) s.matrix[i](r, c) = v[static_cast<std::size_t>(r * 4 + c)];
      s.valid[i] = 1;  // until a status says otherwise
    }
  }
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(f.t[i])) throw InputError(path, frame_key(i, "Timestamp") + ": missing");
  for (auto& [name, s] : f.transforms) {
    const auto st = status_text.find(name);
    for (std::size_t i = 0; i < n; ++i) {
      if (st != status_text.end() && !st->second[i].empty() && st->second[i] != "OK") s.valid[i] = 0;
      if (s.valid[i]) {
        const std::string p = transform_problem(s.matrix[i]);
        if (!p.empty()) throw InputError(path, frame_key(i, name + "Transform") + ": " + p);
      }
    }
  }
  for (std::size_t i = 1; i < n; ++i)
    if (f.t[i] < f.t[i - 1])
      throw InputError(path, frame_key(i, "Timestamp") + ": goes back in time (" + std::to_string(f.t[i]) + " < " +
                                 std::to_string(f.t[i - 1]) + ")");
  // PLUS orientation codes: first letter M/U (marked side left/right), second F/N (far/near
  // at the bottom). robus keeps frames as MF.
  if (const std::string* o = im.field("UltrasoundImageOrientation")) {
    if (o->size() >= 2 && (*o)[0] != 'M' && (*o)[0] != 'U')
      throw InputError(path, "UltrasoundImageOrientation '" + *o + "' is not supported");
    if (o->size() >= 2) flip_frames(&f, (*o)[0] == 'U', (*o)[1] == 'N');
  }
  return f;
}

void write_plus_sequence(const std::string& path, const TrackedFrames& f, bool force) {
  io::ImageFile im;
  im.size = {f.width, f.height, static_cast<int>(f.size())};
  im.voxels = f.pixels;
  im.fields.emplace_back("AnatomicalOrientation", "RAI");
  im.fields.emplace_back("Kinds", "domain domain list");
  im.fields.emplace_back("UltrasoundImageOrientation", "MFA");
  im.fields.emplace_back("UltrasoundImageType", "BRIGHTNESS");
  for (std::size_t i = 0; i < f.size(); ++i) {
    for (const auto& [name, m] : f.static_transforms) {
      im.fields.emplace_back(frame_key(i, name + "Transform"), matrix_text(m));
      im.fields.emplace_back(frame_key(i, name + "TransformStatus"), "OK");
    }
    for (const auto& [name, s] : f.transforms) {
      im.fields.emplace_back(frame_key(i, name + "Transform"), matrix_text(s.matrix[i]));
      im.fields.emplace_back(frame_key(i, name + "TransformStatus"), s.valid[i] ? "OK" : "INVALID");
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.6f", f.t[i]);
    im.fields.emplace_back(frame_key(i, "Timestamp"), buf);
    im.fields.emplace_back(frame_key(i, "ImageStatus"), f.image_valid.empty() || f.image_valid[i] ? "OK" : "INVALID");
  }
  io::write_image_file(path, im, force, true);
}

Eigen::Matrix4d image_to_probe_mm(const io::UltrasoundStream& us) {
  Eigen::Matrix4d scale = Eigen::Matrix4d::Identity();
  scale(0, 0) = us.spacing_x_m;
  scale(1, 1) = us.spacing_y_m;
  scale(2, 2) = us.spacing_x_m;
  Eigen::Matrix4d m = us.image_to_probe * scale;
  m.topRows<3>() *= 1000.0;
  return m;
}

void set_session_calibration(const Eigen::Matrix4d& m, io::UltrasoundStream* us) {
  const double sx = m.col(0).head<3>().norm() / 1000.0;
  const double sy = m.col(1).head<3>().norm() / 1000.0;
  us->spacing_x_m = sx;
  us->spacing_y_m = sy;
  Eigen::Matrix4d itp = Eigen::Matrix4d::Identity();
  itp.col(0).head<3>() = m.col(0).head<3>() / (1000.0 * sx);
  itp.col(1).head<3>() = m.col(1).head<3>() / (1000.0 * sy);
  itp.col(2).head<3>() = itp.col(0).head<3>().cross(itp.col(1).head<3>()).normalized();
  itp.col(3).head<3>() = m.col(3).head<3>() / 1000.0;
  us->image_to_probe = itp;
}

TrackedFrames tracked_frames_from_session(const io::Session& s, const std::string& path) {
  if (!s.ultrasound) throw InputError(path, "/streams/ultrasound: missing (this tool needs it)");
  if (!s.probe_pose) throw InputError(path, "/streams/probe_pose: missing (this tool needs it)");
  const auto& us = *s.ultrasound;
  const auto& pp = *s.probe_pose;
  if (pp.size() != us.size())
    throw InputError(path, "/streams/probe_pose: " + std::to_string(pp.size()) + " poses for " + std::to_string(us.size()) +
                               " images: not synchronised to the image times (run sync-frames first)");
  for (std::size_t i = 0; i < us.size(); ++i)
    if (std::abs(pp.t[i] - us.t[i]) > 1e-9)
      throw InputError(path, "/streams/probe_pose: pose " + std::to_string(i) +
                                 " is not at its image's time (run sync-frames first)");
  if (!(us.spacing_x_m > 0 && us.spacing_y_m > 0)) throw InputError(path, "/streams/ultrasound: pixel_spacing_m must be positive");
  TrackedFrames f;
  TransformStream& stream = frames_from_session_images(us, pp, path, &f);
  if (const auto p = transform_problem(f.static_transforms.at("ImageToProbe")); !p.empty())
    throw InputError(path, "/streams/ultrasound: image_to_probe: " + p);
  for (std::size_t i = 0; i < pp.size(); ++i) {
    stream.matrix[i] = pose_matrix(pp.position[i] * 1000.0, pp.orientation[i].normalized());
    stream.valid[i] = pp.status[i];
  }
  return f;
}

TransformStream& frames_from_session_images(const io::UltrasoundStream& us, const io::PoseStream& pose,
                                            const std::string& path, TrackedFrames* frames) {
  TrackedFrames& f = *frames;
  f.source = path;
  f.width = us.width;
  f.height = us.height;
  f.pixels = us.pixels;
  f.t = us.t;
  f.image_valid.assign(us.size(), 1);
  f.static_transforms["ImageToProbe"] = image_to_probe_mm(us);
  TransformStream& stream = f.transforms[capitalise(pose.body) + "To" + capitalise(pose.frame)];
  stream.matrix.assign(us.size(), Eigen::Matrix4d::Identity());
  stream.valid.assign(us.size(), 0);
  return stream;
}

namespace {

TrackedFrames read_tracked(const std::string& path, bool session_pixels) {
  const std::string ext = file_extension(path);
  if (ext == "h5" || ext == "hdf5") {
    io::SessionRequirements req;
    req.ultrasound = true;
    req.probe_pose = true;
    req.skip_pixels = !session_pixels;
    return tracked_frames_from_session(io::read_session(path, req), path);
  }
  if (ext == "mha" || ext == "mhd" || ext == "nrrd") return read_plus_sequence(path);
  throw UsageError(path + ": tracked frames must be a session (.h5) or a PLUS sequence (.mha, .nrrd)");
}

}  // namespace

TrackedFrames read_tracked_frames(const std::string& path) { return read_tracked(path, true); }
TrackedFrames read_tracked_poses(const std::string& path) { return read_tracked(path, false); }

FrameImages::FrameImages(const TrackedFrames& tracked) : tracked_(tracked) {
  const std::size_t frame_px = static_cast<std::size_t>(tracked.width) * tracked.height;
  if (tracked.pixels.size() == frame_px * tracked.size()) return;  // in memory
  reader_ = std::make_unique<io::SessionFrameReader>(tracked.source);
  if (reader_->width() != tracked.width || reader_->height() != tracked.height || reader_->size() != tracked.size())
    throw InputError(tracked.source, "/streams/ultrasound/frames: " + std::to_string(reader_->size()) + " frames of " +
                                         std::to_string(reader_->width()) + "x" + std::to_string(reader_->height()) +
                                         ", the stream's metadata says " + std::to_string(tracked.size()) + " of " +
                                         std::to_string(tracked.width) + "x" + std::to_string(tracked.height));
}

FrameImages::~FrameImages() = default;

const std::vector<const std::uint8_t*>& FrameImages::load(const std::vector<std::size_t>& indices) {
  pixels_.clear();
  if (!reader_) {
    for (std::size_t i : indices) pixels_.push_back(tracked_.frame(i));
    return pixels_;
  }
  const std::size_t frame_px = static_cast<std::size_t>(tracked_.width) * tracked_.height;
  storage_.resize(frame_px * indices.size());
  // Runs of consecutive frames in one hyperslab read each.
  for (std::size_t k = 0; k < indices.size();) {
    std::size_t run = 1;
    while (k + run < indices.size() && indices[k + run] == indices[k] + run) ++run;
    reader_->read(indices[k], run, storage_.data() + k * frame_px);
    k += run;
  }
  for (std::size_t k = 0; k < indices.size(); ++k) pixels_.push_back(storage_.data() + k * frame_px);
  return pixels_;
}

std::optional<Eigen::Matrix4d> find_transform(const TrackedFrames& f, const std::string& from, const std::string& to,
                                              std::size_t i, bool* valid) {
  // Edges: name -> (neighbour, matrix mapping this frame into the neighbour, valid).
  struct Edge {
    std::string to;
    Eigen::Matrix4d m;
    bool valid;
  };
  std::map<std::string, std::vector<Edge>> g;
  auto add = [&](const std::string& name, const Eigen::Matrix4d& m, bool ok) {
    std::string a, b;
    if (!split_transform_name(name, &a, &b)) return;
    g[a].push_back({b, m, ok});
    g[b].push_back({a, ok ? Eigen::Matrix4d(m.inverse()) : Eigen::Matrix4d::Identity(), ok});
  };
  for (const auto& [name, m] : f.static_transforms) add(name, m, true);
  for (const auto& [name, s] : f.transforms) add(name, s.matrix[i], s.valid[i] != 0);
  if (from == to) {
    *valid = true;
    return Eigen::Matrix4d::Identity();
  }
  std::map<std::string, std::pair<Eigen::Matrix4d, bool>> reached;  // frame -> (from->frame, valid)
  reached[from] = {Eigen::Matrix4d::Identity(), true};
  std::deque<std::string> queue{from};
  while (!queue.empty()) {
    const std::string a = queue.front();
    queue.pop_front();
    for (const auto& e : g[a]) {
      if (reached.count(e.to)) continue;
      const auto& [m, ok] = reached[a];
      reached[e.to] = {e.m * m, ok && e.valid};
      if (e.to == to) {
        *valid = reached[e.to].second;
        return reached[e.to].first;
      }
      queue.push_back(e.to);
    }
  }
  *valid = false;
  return std::nullopt;
}

std::vector<std::string> frame_names(const TrackedFrames& f) {
  std::set<std::string> names;
  auto add = [&](const std::string& n) {
    std::string a, b;
    if (split_transform_name(n, &a, &b)) { names.insert(a); names.insert(b); }
  };
  for (const auto& [n, m] : f.static_transforms) add(n);
  for (const auto& [n, s] : f.transforms) add(n);
  return {names.begin(), names.end()};
}

}  // namespace robus::volume
