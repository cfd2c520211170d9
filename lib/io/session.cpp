#include "io/session.h"

#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "io/hdf5_util.h"
#include "io/session_writer.h"

namespace robus::io {
namespace {

using h5::read_f64;

std::vector<Eigen::Vector3d> unflatten3(const std::vector<double>& d) {
  std::vector<Eigen::Vector3d> out(d.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {d[3 * i], d[3 * i + 1], d[3 * i + 2]};
  return out;
}

Eigen::MatrixXd from_row_major(const std::vector<double>& d, hsize_t rows, hsize_t cols) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  for (hsize_t r = 0; r < rows; ++r)
    for (hsize_t c = 0; c < cols; ++c)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = d[r * cols + c];
  return m;
}

std::vector<double> read_device_time(const H5::Group& g, const std::string& file, std::size_t n,
                                     const std::string& where) {
  if (!h5::exists(g, "t_device")) return {};
  std::vector<hsize_t> shape;
  auto t = read_f64(g, "t_device", file, {}, &shape);
  if (shape.size() != 1 || t.size() != n)
    throw InputError(file, where + "/t_device: expected one value per sample");
  return t;
}

std::string check_time(const std::vector<double>& t, const std::string& what) {
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite(t[i])) return what + "/t[" + std::to_string(i) + "] is not finite";
    if (i && t[i] < t[i - 1])
      return what + "/t decreases at sample " + std::to_string(i);
  }
  return "";
}

template <typename T>
std::string check_size(const std::vector<T>& v, std::size_t n, const std::string& what) {
  if (v.size() != n)
    return what + " has " + std::to_string(v.size()) + " samples, t has " + std::to_string(n);
  return "";
}

std::vector<double> read_time(const H5::Group& g, const std::string& file) {
  std::vector<hsize_t> shape;
  auto t = read_f64(g, "t", file, {}, &shape);
  if (shape.size() != 1)
    throw InputError(file, h5::object_path(g) + "/t: expected a 1-D time base");
  return t;
}

void expect_rows(const std::vector<hsize_t>& shape, std::size_t n, const std::string& file,
                 const std::string& where) {
  if (shape.empty() || shape[0] != n)
    throw InputError(file, where + ": has " + std::to_string(shape.empty() ? 0 : shape[0]) +
                               " rows but t has " + std::to_string(n) + " samples");
}

}  // namespace

std::string validate(const Session& s) {
  std::string e;
  if (s.probe_pose) {
    const auto& p = *s.probe_pose;
    if (!(e = check_time(p.t, "probe_pose")).empty()) return e;
    if (!(e = check_size(p.position, p.size(), "probe_pose/position")).empty()) return e;
    if (!(e = check_size(p.orientation, p.size(), "probe_pose/orientation")).empty()) return e;
    if (!(e = check_size(p.status, p.size(), "probe_pose/status")).empty()) return e;
    if (!p.t_device.empty() && !(e = check_size(p.t_device, p.size(), "probe_pose/t_device")).empty()) return e;
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (!p.status[i]) continue;
      if (!p.position[i].allFinite())
        return "probe_pose/position[" + std::to_string(i) + "] is not finite";
      const double norm = p.orientation[i].coeffs().norm();
      if (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-6)
        return "probe_pose/orientation[" + std::to_string(i) + "] is not a unit quaternion";
    }
  }
  if (s.wrench) {
    const auto& w = *s.wrench;
    if (!(e = check_time(w.t, "wrench")).empty()) return e;
    if (!(e = check_size(w.force, w.size(), "wrench/force")).empty()) return e;
    if (!(e = check_size(w.torque, w.size(), "wrench/torque")).empty()) return e;
    if (!w.t_device.empty() && !(e = check_size(w.t_device, w.size(), "wrench/t_device")).empty()) return e;
    if (!w.sequence.empty() && !(e = check_size(w.sequence, w.size(), "wrench/sequence")).empty()) return e;
  }
  if (s.ultrasound) {
    const auto& u = *s.ultrasound;
    if (!(e = check_time(u.t, "ultrasound")).empty()) return e;
    if (!u.t_device.empty() && !(e = check_size(u.t_device, u.size(), "ultrasound/t_device")).empty()) return e;
    if (u.width <= 0 || u.height <= 0) {
      if (u.size()) return "ultrasound frames have no size";
    }
    const std::size_t expect = u.size() * static_cast<std::size_t>(std::max(u.width, 0)) *
                               static_cast<std::size_t>(std::max(u.height, 0));
    if (!u.pixels.empty() && u.pixels.size() != expect)
      return "ultrasound/frames holds " + std::to_string(u.pixels.size()) + " pixels, expected " +
             std::to_string(expect);
    if (!(u.spacing_x_m > 0.0 && u.spacing_y_m > 0.0) && u.size())
      return "ultrasound pixel spacing must be positive";
  }
  if (s.joint_state) {
    const auto& j = *s.joint_state;
    if (!(e = check_time(j.t, "joint_state")).empty()) return e;
    const auto n = static_cast<Eigen::Index>(j.size());
    if (j.q.rows() != n || j.dq.rows() != n || j.tau.rows() != n)
      return "joint_state q/dq/tau rows do not match t";
    if (j.dq.cols() != j.q.cols() || j.tau.cols() != j.q.cols())
      return "joint_state q/dq/tau have different joint counts";
  }
  if (s.commands) {
    const auto& c = *s.commands;
    if (!(e = check_time(c.t, "commands")).empty()) return e;
    for (const auto& [name, m] : c.channels)
      if (m.rows() != static_cast<Eigen::Index>(c.size()))
        return "commands/" + name + " rows do not match t";
  }
  for (std::size_t i = 0; i < s.annotations.size(); ++i) {
    const auto& a = s.annotations[i];
    if (!std::isfinite(a.t_start) || !std::isfinite(a.t_end) || a.t_end < a.t_start)
      return "annotation " + std::to_string(i) + " has an invalid time range";
  }
  return "";
}

void write_session(const std::string& path, const Session& s, bool force) {
  write_session(path, s, force, [&s](std::size_t i) { return s.ultrasound->frame(i); });
}

namespace {

void check_format(const H5::H5File& file, const std::string& path) {
  H5::Group root = file.openGroup("/");
  if (!root.attrExists("format"))
    throw InputError(path, "not a robus session: root attribute 'format' missing");
  const std::string format = h5::get_attr_string(root, "format", path, "/");
  if (format != kSessionFormat)
    throw InputError(path, "not a robus session: format is '" + format + "', expected '" +
                               kSessionFormat + "'");
  const std::string version = h5::get_attr_string(root, "format_version", path, "/");
  int major = -1;
  try {
    major = std::stoi(version);
  } catch (const std::exception&) {
  }
  if (major != kSessionVersionMajor)
    throw InputError(path, "session format version " + version + " is not supported (this robus reads " +
                               std::to_string(kSessionVersionMajor) + ".x)");
}

H5::Group open_stream(const H5::H5File& file, const std::string& name, bool required,
                      const std::string& path, bool* present) {
  *present = h5::exists(file.openGroup("/"), "streams/" + name);
  if (!*present) {
    if (required) throw InputError(path, "/streams/" + name + ": missing (this tool needs it)");
    return H5::Group();
  }
  return file.openGroup("streams/" + name);
}

}  // namespace

Session read_session(const std::string& path, const SessionRequirements& req) {
  H5::H5File file = h5::open_read(path);
  Session s;
  try {
    check_format(file, path);
    H5::Group root = file.openGroup("/");
    if (root.attrExists("provenance")) {
      try {
        s.provenance = Provenance::from_json(
            nlohmann::json::parse(h5::get_attr_string(root, "provenance", path, "/")));
      } catch (const nlohmann::json::exception&) {
        throw InputError(path, "/: attribute 'provenance' is not valid JSON");
      }
    }
    if (!h5::exists(root, "streams")) throw InputError(path, "/streams: missing");
    bool present = false;

    H5::Group g = open_stream(file, "probe_pose", req.probe_pose, path, &present);
    if (present) {
      PoseStream p;
      p.t = read_time(g, path);
      std::vector<hsize_t> shape;
      p.position = unflatten3(read_f64(g, "position", path, {3}, &shape));
      expect_rows(shape, p.t.size(), path, "/streams/probe_pose/position");
      auto q = read_f64(g, "orientation", path, {4}, &shape);
      expect_rows(shape, p.t.size(), path, "/streams/probe_pose/orientation");
      p.orientation.resize(p.t.size());
      for (std::size_t i = 0; i < p.t.size(); ++i)
        p.orientation[i] = Eigen::Quaterniond(q[4 * i], q[4 * i + 1], q[4 * i + 2], q[4 * i + 3]);
      // Sessions written before the status dataset existed: every pose was OK.
      if (h5::exists(g, "status")) {
        p.status = h5::read_u8(g, "status", path, &shape);
        if (shape.size() != 1) throw InputError(path, "/streams/probe_pose/status: expected 1-D");
        expect_rows(shape, p.t.size(), path, "/streams/probe_pose/status");
      } else {
        p.status.assign(p.t.size(), 1);
      }
      if (g.attrExists("frame")) p.frame = h5::get_attr_string(g, "frame", path, "/streams/probe_pose");
      if (g.attrExists("body")) p.body = h5::get_attr_string(g, "body", path, "/streams/probe_pose");
      p.t_device = read_device_time(g, path, p.t.size(), "/streams/probe_pose");
      s.probe_pose = std::move(p);
    }

    g = open_stream(file, "wrench", req.wrench, path, &present);
    if (present) {
      WrenchStream w;
      w.t = read_time(g, path);
      std::vector<hsize_t> shape;
      w.force = unflatten3(read_f64(g, "force", path, {3}, &shape));
      expect_rows(shape, w.t.size(), path, "/streams/wrench/force");
      w.torque = unflatten3(read_f64(g, "torque", path, {3}, &shape));
      expect_rows(shape, w.t.size(), path, "/streams/wrench/torque");
      if (g.attrExists("frame")) w.frame = h5::get_attr_string(g, "frame", path, "/streams/wrench");
      w.t_device = read_device_time(g, path, w.t.size(), "/streams/wrench");
      if (h5::exists(g, "sequence")) {
        auto seq = read_f64(g, "sequence", path, {}, &shape);
        if (seq.size() != w.t.size()) throw InputError(path, "/streams/wrench/sequence: expected one value per sample");
        for (double v : seq) w.sequence.push_back(static_cast<std::uint32_t>(v));
      }
      s.wrench = std::move(w);
    }

    g = open_stream(file, "ultrasound", req.ultrasound, path, &present);
    if (present) {
      UltrasoundStream u;
      u.t = read_time(g, path);
      if (!h5::exists(g, "frames")) throw InputError(path, "/streams/ultrasound/frames: missing");
      H5::DataSet ds = g.openDataSet("frames");
      auto shape = h5::shape_of(ds);
      if (shape.size() != 3)
        throw InputError(path, "/streams/ultrasound/frames: expected N x H x W, found rank " +
                                   std::to_string(shape.size()));
      expect_rows(shape, u.t.size(), path, "/streams/ultrasound/frames");
      u.height = static_cast<int>(shape[1]);
      u.width = static_cast<int>(shape[2]);
      if (!req.skip_pixels) u.pixels = h5::read_u8(g, "frames", path, &shape);
      auto sp = h5::get_attr_f64(g, "pixel_spacing_m", path, "/streams/ultrasound");
      if (sp.size() != 2) throw InputError(path, "/streams/ultrasound: pixel_spacing_m needs 2 values");
      u.spacing_x_m = sp[0];
      u.spacing_y_m = sp[1];
      auto m = h5::get_attr_f64(g, "image_to_probe", path, "/streams/ultrasound");
      if (m.size() != 16) throw InputError(path, "/streams/ultrasound: image_to_probe needs 16 values");
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) u.image_to_probe(r, c) = m[static_cast<std::size_t>(r * 4 + c)];
      u.t_device = read_device_time(g, path, u.t.size(), "/streams/ultrasound");
      s.ultrasound = std::move(u);
    }

    g = open_stream(file, "joint_state", req.joint_state, path, &present);
    if (present) {
      JointStream j;
      j.t = read_time(g, path);
      std::vector<hsize_t> shape;
      auto q = read_f64(g, "q", path, {0}, &shape);
      expect_rows(shape, j.t.size(), path, "/streams/joint_state/q");
      const hsize_t dof = shape[1];
      j.q = from_row_major(q, j.t.size(), dof);
      j.dq = from_row_major(read_f64(g, "dq", path, {dof}, &shape), j.t.size(), dof);
      expect_rows(shape, j.t.size(), path, "/streams/joint_state/dq");
      j.tau = from_row_major(read_f64(g, "tau", path, {dof}, &shape), j.t.size(), dof);
      expect_rows(shape, j.t.size(), path, "/streams/joint_state/tau");
      s.joint_state = std::move(j);
    }

    g = open_stream(file, "commands", req.commands, path, &present);
    if (present) {
      CommandStream c;
      c.t = read_time(g, path);
      for (hsize_t i = 0; i < g.getNumObjs(); ++i) {
        const std::string name = g.getObjnameByIdx(i);
        if (name == "t") continue;
        std::vector<hsize_t> shape;
        auto d = read_f64(g, name, path, {0}, &shape);
        expect_rows(shape, c.t.size(), path, "/streams/commands/" + name);
        c.channels[name] = from_row_major(d, shape[0], shape[1]);
        H5::DataSet ds = g.openDataSet(name);
        if (ds.attrExists("units"))
          c.units[name] = h5::get_attr_string(ds, "units", path, "/streams/commands/" + name);
      }
      s.commands = std::move(c);
    }

    if (h5::exists(root, "annotations")) {
      H5::Group a = file.openGroup("annotations");
      std::vector<hsize_t> shape;
      auto t0 = read_f64(a, "t_start", path, {}, &shape);
      auto t1 = read_f64(a, "t_end", path, {}, &shape);
      auto organ = h5::read_strings(a, "organ", path);
      auto plane = h5::read_strings(a, "plane", path);
      auto text = h5::read_strings(a, "text", path);
      const std::size_t n = t0.size();
      if (t1.size() != n || organ.size() != n || plane.size() != n || text.size() != n)
        throw InputError(path, "/annotations: t_start, t_end, organ, plane and text differ in length");
      for (std::size_t i = 0; i < n; ++i) s.annotations.push_back({t0[i], t1[i], organ[i], plane[i], text[i]});
    }

    if (h5::exists(root, "metadata")) {
      H5::Group m = file.openGroup("metadata");
      for (hsize_t i = 0; i < m.getNumObjs(); ++i) {
        const std::string name = m.getObjnameByIdx(i);
        const std::string text = h5::read_string(m, name, path);
        try {
          s.metadata[name] = nlohmann::json::parse(text);
        } catch (const nlohmann::json::exception&) {
          throw InputError(path, "/metadata/" + name + ": not valid JSON");
        }
      }
    }
  } catch (const H5::Exception& e) {
    throw InputError(path, "unreadable session file (" + e.getDetailMsg() + ")");
  }
  const std::string problem = validate(s);
  if (!problem.empty()) throw InputError(path, problem);
  return s;
}

struct SessionFrameReader::Dataset {
  H5::H5File file;
  H5::DataSet frames;
};

SessionFrameReader::SessionFrameReader(const std::string& path) : path_(path), dataset_(std::make_unique<Dataset>()) {
  dataset_->file = h5::open_read(path);
  try {
    check_format(dataset_->file, path);
    if (!h5::exists(dataset_->file.openGroup("/"), "streams/ultrasound/frames"))
      throw InputError(path, "/streams/ultrasound/frames: missing (this tool needs it)");
    dataset_->frames = dataset_->file.openDataSet("streams/ultrasound/frames");
    const auto shape = h5::shape_of(dataset_->frames);
    if (shape.size() != 3) throw InputError(path, "/streams/ultrasound/frames: expected N x H x W");
    frames_ = static_cast<std::size_t>(shape[0]);
    height_ = static_cast<int>(shape[1]);
    width_ = static_cast<int>(shape[2]);
  } catch (const H5::Exception& e) {
    throw InputError(path, "unreadable session file (" + e.getDetailMsg() + ")");
  }
}

SessionFrameReader::~SessionFrameReader() = default;

void SessionFrameReader::read(std::size_t first, std::size_t count, std::uint8_t* out) const {
  if (count == 0) return;
  if (first + count > frames_ || first + count < first)
    throw InputError(path_, (count == 1 ? "frame " + std::to_string(first)
                                        : "frames " + std::to_string(first) + ".." + std::to_string(first + count - 1)) +
                                " requested, the session has " + std::to_string(frames_) + " frames");
  try {
    H5::DataSpace file_space = dataset_->frames.getSpace();
    const hsize_t start[3] = {first, 0, 0};
    const hsize_t extent[3] = {count, static_cast<hsize_t>(height_), static_cast<hsize_t>(width_)};
    file_space.selectHyperslab(H5S_SELECT_SET, extent, start);
    H5::DataSpace memory_space(3, extent);
    dataset_->frames.read(out, H5::PredType::NATIVE_UINT8, memory_space, file_space);
  } catch (const H5::Exception& e) {
    throw InputError(path_, "/streams/ultrasound/frames: unreadable frames " + std::to_string(first) + ".." +
                                std::to_string(first + count - 1) + " (" + e.getDetailMsg() + ")");
  }
}

std::vector<std::vector<std::uint8_t>> read_frames(const std::string& path,
                                                   const std::vector<std::size_t>& indices,
                                                   int* width, int* height) {
  const SessionFrameReader reader(path);
  *width = reader.width();
  *height = reader.height();
  std::vector<std::vector<std::uint8_t>> out;
  for (std::size_t idx : indices) {
    std::vector<std::uint8_t> buf(static_cast<std::size_t>(reader.width()) * reader.height());
    reader.read(idx, 1, buf.data());
    out.push_back(std::move(buf));
  }
  return out;
}

}  // namespace robus::io
