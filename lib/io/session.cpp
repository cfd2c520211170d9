#include "io/session.h"

#include <cmath>
#include <sstream>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "io/hdf5_util.h"

namespace robus::io {
namespace {

using h5::read_f64;

std::string version_string() {
  return std::to_string(kSessionVersionMajor) + "." + std::to_string(kSessionVersionMinor);
}

std::vector<double> flatten3(const std::vector<Eigen::Vector3d>& v) {
  std::vector<double> out;
  out.reserve(v.size() * 3);
  for (const auto& p : v) out.insert(out.end(), {p.x(), p.y(), p.z()});
  return out;
}

std::vector<Eigen::Vector3d> unflatten3(const std::vector<double>& d) {
  std::vector<Eigen::Vector3d> out(d.size() / 3);
  for (std::size_t i = 0; i < out.size(); ++i) out[i] = {d[3 * i], d[3 * i + 1], d[3 * i + 2]};
  return out;
}

std::vector<double> row_major(const Eigen::MatrixXd& m) {
  std::vector<double> out(static_cast<std::size_t>(m.size()));
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c)
      out[static_cast<std::size_t>(r * m.cols() + c)] = m(r, c);
  return out;
}

Eigen::MatrixXd from_row_major(const std::vector<double>& d, hsize_t rows, hsize_t cols) {
  Eigen::MatrixXd m(static_cast<Eigen::Index>(rows), static_cast<Eigen::Index>(cols));
  for (hsize_t r = 0; r < rows; ++r)
    for (hsize_t c = 0; c < cols; ++c)
      m(static_cast<Eigen::Index>(r), static_cast<Eigen::Index>(c)) = d[r * cols + c];
  return m;
}

void write_time(H5::Group& g, const std::vector<double>& t) {
  h5::write_f64(g, "t", t, {t.size()});
  H5::DataSet ds = g.openDataSet("t");
  h5::set_attr(ds, "units", "s");
}

void write_units(H5::Group& g, const std::string& name, const std::string& units) {
  H5::DataSet ds = g.openDataSet(name);
  h5::set_attr(ds, "units", units);
}

// The device's own clock (optional): kept beside the host-clock `t` of recordings.
void write_device_time(H5::Group& g, const std::vector<double>& t_device) {
  if (t_device.empty()) return;
  h5::write_f64(g, "t_device", t_device, {t_device.size()});
  H5::DataSet ds = g.openDataSet("t_device");
  h5::set_attr(ds, "units", "s");
  h5::set_attr(ds, "meaning", "timestamp of the device's own clock; NaN when the device gave none");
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
  const std::string problem = validate(s);
  if (!problem.empty()) throw RuntimeFailure(path + ": refusing to write an invalid session: " + problem);
  AtomicOutput out(path, force);
  {
    H5::H5File file(out.temp_path(), H5F_ACC_TRUNC);
    H5::Group root = file.openGroup("/");
    h5::set_attr(root, "format", kSessionFormat);
    h5::set_attr(root, "format_version", version_string());
    h5::set_attr(root, "provenance", provenance().to_json().dump());

    H5::Group root_g = file.openGroup("/");
    H5::Group meta = h5::create_group(root_g, "metadata");
    for (const auto& [name, doc] : s.metadata) h5::write_string(meta, name, doc.dump());

    H5::Group streams = h5::create_group(root_g, "streams");
    if (s.probe_pose) {
      const auto& p = *s.probe_pose;
      H5::Group g = h5::create_group(streams, "probe_pose");
      h5::set_attr(g, "frame", p.frame);
      h5::set_attr(g, "body", p.body);
      write_time(g, p.t);
      h5::write_f64(g, "position", flatten3(p.position), {p.size(), 3});
      write_units(g, "position", "m");
      std::vector<double> q;
      q.reserve(p.size() * 4);
      for (const auto& o : p.orientation) q.insert(q.end(), {o.w(), o.x(), o.y(), o.z()});
      h5::write_f64(g, "orientation", q, {p.size(), 4});
      {
        H5::DataSet ds = g.openDataSet("orientation");
        h5::set_attr(ds, "units", "1");
        h5::set_attr(ds, "component_order", "w,x,y,z");
      }
      h5::write_u8(g, "status", p.status, {p.size()});
      {
        H5::DataSet ds = g.openDataSet("status");
        h5::set_attr(ds, "meaning", "1 = valid pose, 0 = missing or invalid");
      }
      write_device_time(g, p.t_device);
    }
    if (s.wrench) {
      const auto& w = *s.wrench;
      H5::Group g = h5::create_group(streams, "wrench");
      h5::set_attr(g, "frame", w.frame);
      h5::set_attr(g, "convention", "force applied by the probe on the tissue");
      write_time(g, w.t);
      h5::write_f64(g, "force", flatten3(w.force), {w.size(), 3});
      write_units(g, "force", "N");
      h5::write_f64(g, "torque", flatten3(w.torque), {w.size(), 3});
      write_units(g, "torque", "N m");
      write_device_time(g, w.t_device);
      if (!w.sequence.empty()) {
        std::vector<double> seq(w.sequence.begin(), w.sequence.end());
        h5::write_f64(g, "sequence", seq, {seq.size()});
        write_units(g, "sequence", "1");
      }
    }
    if (s.ultrasound) {
      const auto& u = *s.ultrasound;
      H5::Group g = h5::create_group(streams, "ultrasound");
      write_time(g, u.t);
      const auto h = static_cast<hsize_t>(u.height), w = static_cast<hsize_t>(u.width);
      h5::write_u8(g, "frames", u.pixels, {u.size(), h, w}, /*chunk_rows=*/1);
      h5::set_attr(g, "pixel_spacing_m", std::vector<double>{u.spacing_x_m, u.spacing_y_m});
      std::vector<double> m(16);
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) m[static_cast<std::size_t>(r * 4 + c)] = u.image_to_probe(r, c);
      h5::set_attr(g, "image_to_probe", m);
      write_device_time(g, u.t_device);
    }
    if (s.joint_state) {
      const auto& j = *s.joint_state;
      H5::Group g = h5::create_group(streams, "joint_state");
      write_time(g, j.t);
      const hsize_t n = j.size(), dof = static_cast<hsize_t>(j.q.cols());
      h5::write_f64(g, "q", row_major(j.q), {n, dof});
      write_units(g, "q", "rad");
      h5::write_f64(g, "dq", row_major(j.dq), {n, dof});
      write_units(g, "dq", "rad/s");
      h5::write_f64(g, "tau", row_major(j.tau), {n, dof});
      write_units(g, "tau", "N m");
    }
    if (s.commands) {
      const auto& c = *s.commands;
      H5::Group g = h5::create_group(streams, "commands");
      write_time(g, c.t);
      for (const auto& [name, m] : c.channels) {
        h5::write_f64(g, name, row_major(m), {c.size(), static_cast<hsize_t>(m.cols())});
        auto it = c.units.find(name);
        write_units(g, name, it == c.units.end() ? "" : it->second);
      }
    }
    if (!s.annotations.empty()) {
      H5::Group g = h5::create_group(root_g, "annotations");
      std::vector<double> t0, t1;
      std::vector<std::string> organ, plane, text;
      for (const auto& a : s.annotations) {
        t0.push_back(a.t_start);
        t1.push_back(a.t_end);
        organ.push_back(a.organ);
        plane.push_back(a.plane);
        text.push_back(a.text);
      }
      h5::write_f64(g, "t_start", t0, {t0.size()});
      h5::write_f64(g, "t_end", t1, {t1.size()});
      h5::write_strings(g, "organ", organ);
      h5::write_strings(g, "plane", plane);
      h5::write_strings(g, "text", text);
    }
    file.close();
  }
  out.commit();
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
      p.status = h5::read_u8(g, "status", path, &shape);
      if (shape.size() != 1) throw InputError(path, "/streams/probe_pose/status: expected 1-D");
      expect_rows(shape, p.t.size(), path, "/streams/probe_pose/status");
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
