#include "io/session_writer.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "core/atomic_output.h"
#include "core/errors.h"
#include "core/provenance.h"
#include "io/hdf5_util.h"

namespace robus::io {
namespace {

using h5::RowAppender;

void set_units(RowAppender& a, const std::string& units) { h5::set_attr(a.dataset(), "units", units); }

void set_units(H5::Group& g, const std::string& dataset, const std::string& units) {
  H5::DataSet ds = g.openDataSet(dataset);
  h5::set_attr(ds, "units", units);
}

// The time base of one stream and its optional device clock, checked as samples arrive.
class TimeColumns {
 public:
  TimeColumns(H5::Group& g, const std::string& stream, const StreamColumns& columns, hsize_t chunk, int level)
      : stream_(stream), t_(g, "t", H5::PredType::NATIVE_DOUBLE, {}, chunk, level, true) {
    set_units(t_, "s");
    if (columns.device_time) {
      t_device_.emplace(g, "t_device", H5::PredType::NATIVE_DOUBLE, std::vector<hsize_t>{}, chunk, level, true);
      set_units(*t_device_, "s");
      h5::set_attr(t_device_->dataset(), "meaning",
                   "timestamp of the device's own clock; NaN when the device gave none");
    }
  }
  // "" when `t` may follow the samples so far, else what is wrong.
  std::string check(double t) const {
    if (!std::isfinite(t)) return stream_ + "/t[" + std::to_string(t_.rows()) + "] is not finite";
    if (t_.rows() && t < last_) return stream_ + "/t decreases at sample " + std::to_string(t_.rows());
    return "";
  }
  void add(double t, double t_device) {
    t_.append(&t, 1);
    if (t_device_) t_device_->append(&t_device, 1);
    last_ = t;
  }
  void flush() {
    t_.flush();
    if (t_device_) t_device_->flush();
  }
  std::size_t size() const { return static_cast<std::size_t>(t_.rows()); }

 private:
  std::string stream_;
  RowAppender t_;
  std::optional<RowAppender> t_device_;
  double last_ = 0.0;
};

struct PoseColumns {
  H5::Group group;
  TimeColumns time;
  RowAppender position, orientation, status;
  PoseColumns(H5::Group g, const StreamColumns& c, hsize_t chunk, int level)
      : group(g),
        time(group, "probe_pose", c, chunk, level),
        position(group, "position", H5::PredType::NATIVE_DOUBLE, {3}, chunk, level, true),
        orientation(group, "orientation", H5::PredType::NATIVE_DOUBLE, {4}, chunk, level, true),
        status(group, "status", H5::PredType::NATIVE_UINT8, {}, chunk, level, false) {
    set_units(position, "m");
    set_units(orientation, "1");
    h5::set_attr(orientation.dataset(), "component_order", "w,x,y,z");
    h5::set_attr(status.dataset(), "meaning",
                 "1 = OK (a valid pose), 0 = INVALID (missing or invalid: a tracker dropout; PLUS's "
                 "TransformStatus INVALID); readers treat INVALID samples as missing");
  }
  void flush() {
    time.flush();
    position.flush();
    orientation.flush();
    status.flush();
  }
};

struct WrenchColumns {
  H5::Group group;
  TimeColumns time;
  RowAppender force, torque;
  std::optional<RowAppender> sequence;
  WrenchColumns(H5::Group g, const StreamColumns& c, hsize_t chunk, int level)
      : group(g),
        time(group, "wrench", c, chunk, level),
        force(group, "force", H5::PredType::NATIVE_DOUBLE, {3}, chunk, level, true),
        torque(group, "torque", H5::PredType::NATIVE_DOUBLE, {3}, chunk, level, true) {
    set_units(force, "N");
    set_units(torque, "N m");
    if (c.sequence) {
      sequence.emplace(group, "sequence", H5::PredType::NATIVE_DOUBLE, std::vector<hsize_t>{}, chunk, level, true);
      set_units(*sequence, "1");
    }
  }
  void flush() {
    time.flush();
    force.flush();
    torque.flush();
    if (sequence) sequence->flush();
  }
};

struct FrameColumns {
  H5::Group group;
  TimeColumns time;
  RowAppender frames;
  FrameColumns(H5::Group g, int width, int height, const StreamColumns& c, hsize_t chunk, int level, int frame_level)
      : group(g),
        time(group, "ultrasound", c, chunk, level),
        frames(group, "frames", H5::PredType::NATIVE_UINT8,
               {static_cast<hsize_t>(height), static_cast<hsize_t>(width)}, 1, frame_level, false) {}
  void flush() {
    time.flush();
    frames.flush();
  }
};

std::vector<double> row_major(const Eigen::MatrixXd& m) {
  std::vector<double> out(static_cast<std::size_t>(m.size()));
  for (Eigen::Index r = 0; r < m.rows(); ++r)
    for (Eigen::Index c = 0; c < m.cols(); ++c) out[static_cast<std::size_t>(r * m.cols() + c)] = m(r, c);
  return out;
}

}  // namespace

struct SessionWriter::Impl {
  SessionWriterOptions options;
  AtomicOutput out;
  H5::H5File file;
  H5::Group root, metadata, streams;
  std::optional<PoseColumns> pose;
  std::optional<WrenchColumns> wrench;
  std::optional<FrameColumns> ultrasound;
  int width = 0, height = 0;
  bool spacing_ok = false;

  Impl(const std::string& path, bool force, const SessionWriterOptions& o)
      : options(o), out(path, force), file(out.temp_path(), H5F_ACC_TRUNC) {
    root = file.openGroup("/");
    h5::set_attr(root, "format", kSessionFormat);
    h5::set_attr(root, "format_version",
                 std::to_string(kSessionVersionMajor) + "." + std::to_string(kSessionVersionMinor));
    h5::set_attr(root, "provenance", provenance().to_json().dump());
    metadata = h5::create_group(root, "metadata");
    streams = h5::create_group(root, "streams");
  }
  hsize_t chunk() const { return static_cast<hsize_t>(options.sample_rows_per_chunk); }
  [[noreturn]] void refuse(const std::string& problem) const {
    throw RuntimeFailure(out.path() + ": refusing to write an invalid session: " + problem);
  }
  void check(const std::string& problem) const {
    if (!problem.empty()) refuse(problem);
  }
  // The `t` of a stream written whole (joints, commands).
  void write_time_base(H5::Group& g, const std::string& stream, const std::vector<double>& t) {
    TimeColumns time(g, stream, {}, chunk(), options.sample_deflate_level);
    for (double v : t) {
      check(time.check(v));
      time.add(v, 0.0);
    }
    time.flush();
  }
};

SessionWriter::SessionWriter(const std::string& path, bool force, const SessionWriterOptions& options)
    : impl_(std::make_unique<Impl>(path, force, options)) {}

SessionWriter::~SessionWriter() = default;

void SessionWriter::begin_probe_pose(const std::string& frame, const std::string& body, const StreamColumns& c) {
  if (impl_->pose) throw std::logic_error("SessionWriter: probe_pose begun twice");
  H5::Group g = h5::create_group(impl_->streams, "probe_pose");
  h5::set_attr(g, "frame", frame);
  h5::set_attr(g, "body", body);
  impl_->pose.emplace(g, c, impl_->chunk(), impl_->options.sample_deflate_level);
}

void SessionWriter::add_pose(double t, double t_device, const Eigen::Vector3d& position,
                             const Eigen::Quaterniond& orientation, bool valid) {
  PoseColumns& p = *impl_->pose;
  impl_->check(p.time.check(t));
  const auto at = [&p] { return "[" + std::to_string(p.time.size()) + "]"; };
  if (valid && !position.allFinite()) impl_->refuse("probe_pose/position" + at() + " is not finite");
  const double norm = orientation.coeffs().norm();
  if (valid && (!std::isfinite(norm) || std::abs(norm - 1.0) > 1e-6))
    impl_->refuse("probe_pose/orientation" + at() + " is not a unit quaternion");
  p.time.add(t, t_device);
  p.position.append(position.data(), 1);
  const double q[4] = {orientation.w(), orientation.x(), orientation.y(), orientation.z()};
  p.orientation.append(q, 1);
  const std::uint8_t status = valid ? 1 : 0;
  p.status.append(&status, 1);
}

void SessionWriter::begin_wrench(const std::string& frame, const StreamColumns& c) {
  if (impl_->wrench) throw std::logic_error("SessionWriter: wrench begun twice");
  H5::Group g = h5::create_group(impl_->streams, "wrench");
  h5::set_attr(g, "frame", frame);
  h5::set_attr(g, "convention", "force applied by the probe on the tissue");
  impl_->wrench.emplace(g, c, impl_->chunk(), impl_->options.sample_deflate_level);
}

void SessionWriter::add_wrench(double t, double t_device, std::uint32_t sequence, const Eigen::Vector3d& force,
                               const Eigen::Vector3d& torque) {
  WrenchColumns& w = *impl_->wrench;
  impl_->check(w.time.check(t));
  w.time.add(t, t_device);
  w.force.append(force.data(), 1);
  w.torque.append(torque.data(), 1);
  if (w.sequence) {
    const double s = sequence;
    w.sequence->append(&s, 1);
  }
}

void SessionWriter::begin_ultrasound(int width, int height, double spacing_x_m, double spacing_y_m,
                                     const Eigen::Matrix4d& image_to_probe, const StreamColumns& c) {
  if (impl_->ultrasound) throw std::logic_error("SessionWriter: ultrasound begun twice");
  H5::Group g = h5::create_group(impl_->streams, "ultrasound");
  impl_->ultrasound.emplace(g, std::max(width, 0), std::max(height, 0), c, impl_->chunk(), impl_->options.sample_deflate_level,
                            impl_->options.frame_deflate_level);
  impl_->width = width;
  impl_->height = height;
  impl_->spacing_ok = spacing_x_m > 0.0 && spacing_y_m > 0.0;
  h5::set_attr(g, "pixel_spacing_m", std::vector<double>{spacing_x_m, spacing_y_m});
  std::vector<double> m(16);
  for (int r = 0; r < 4; ++r)
    for (int col = 0; col < 4; ++col) m[static_cast<std::size_t>(r * 4 + col)] = image_to_probe(r, col);
  h5::set_attr(g, "image_to_probe", m);
}

void SessionWriter::add_frame(double t, double t_device, const std::uint8_t* pixels) {
  FrameColumns& u = *impl_->ultrasound;
  if (impl_->width <= 0 || impl_->height <= 0) impl_->refuse("ultrasound frames have no size");
  if (!impl_->spacing_ok) impl_->refuse("ultrasound pixel spacing must be positive");
  impl_->check(u.time.check(t));
  u.time.add(t, t_device);
  u.frames.append(pixels, 1);
}

void SessionWriter::add_deflated_frame(double t, double t_device, const std::uint8_t* zlib_stream, std::size_t bytes) {
  if (impl_->options.frame_deflate_level <= 0)
    throw std::logic_error("SessionWriter: deflated frames need a deflate-compressed frames dataset");
  FrameColumns& u = *impl_->ultrasound;
  if (impl_->width <= 0 || impl_->height <= 0) impl_->refuse("ultrasound frames have no size");
  if (!impl_->spacing_ok) impl_->refuse("ultrasound pixel spacing must be positive");
  impl_->check(u.time.check(t));
  u.time.add(t, t_device);
  u.frames.append_compressed_row(zlib_stream, bytes);
}

void SessionWriter::write_joint_state(const JointStream& j) {
  const auto n = static_cast<Eigen::Index>(j.size());
  if (j.q.rows() != n || j.dq.rows() != n || j.tau.rows() != n) impl_->refuse("joint_state q/dq/tau rows do not match t");
  if (j.dq.cols() != j.q.cols() || j.tau.cols() != j.q.cols())
    impl_->refuse("joint_state q/dq/tau have different joint counts");
  H5::Group g = h5::create_group(impl_->streams, "joint_state");
  impl_->write_time_base(g, "joint_state", j.t);
  const hsize_t rows = j.size(), dof = static_cast<hsize_t>(j.q.cols());
  h5::write_f64(g, "q", row_major(j.q), {rows, dof});
  set_units(g, "q", "rad");
  h5::write_f64(g, "dq", row_major(j.dq), {rows, dof});
  set_units(g, "dq", "rad/s");
  h5::write_f64(g, "tau", row_major(j.tau), {rows, dof});
  set_units(g, "tau", "N m");
}

void SessionWriter::write_commands(const CommandStream& c) {
  for (const auto& [name, m] : c.channels)
    if (m.rows() != static_cast<Eigen::Index>(c.size())) impl_->refuse("commands/" + name + " rows do not match t");
  H5::Group g = h5::create_group(impl_->streams, "commands");
  impl_->write_time_base(g, "commands", c.t);
  for (const auto& [name, m] : c.channels) {
    h5::write_f64(g, name, row_major(m), {c.size(), static_cast<hsize_t>(m.cols())});
    auto it = c.units.find(name);
    set_units(g, name, it == c.units.end() ? "" : it->second);
  }
}

void SessionWriter::write_annotations(const std::vector<Annotation>& annotations) {
  if (annotations.empty()) return;
  std::vector<double> t0, t1;
  std::vector<std::string> organ, plane, text;
  for (std::size_t i = 0; i < annotations.size(); ++i) {
    const auto& a = annotations[i];
    if (!std::isfinite(a.t_start) || !std::isfinite(a.t_end) || a.t_end < a.t_start)
      impl_->refuse("annotation " + std::to_string(i) + " has an invalid time range");
    t0.push_back(a.t_start);
    t1.push_back(a.t_end);
    organ.push_back(a.organ);
    plane.push_back(a.plane);
    text.push_back(a.text);
  }
  H5::Group g = h5::create_group(impl_->root, "annotations");
  h5::write_f64(g, "t_start", t0, {t0.size()});
  h5::write_f64(g, "t_end", t1, {t1.size()});
  h5::write_strings(g, "organ", organ);
  h5::write_strings(g, "plane", plane);
  h5::write_strings(g, "text", text);
}

void SessionWriter::write_metadata(const std::string& name, const nlohmann::json& document) {
  h5::write_string(impl_->metadata, name, document.dump());
}

std::size_t SessionWriter::poses() const { return impl_->pose ? impl_->pose->time.size() : 0; }
std::size_t SessionWriter::wrenches() const { return impl_->wrench ? impl_->wrench->time.size() : 0; }
std::size_t SessionWriter::frames() const { return impl_->ultrasound ? impl_->ultrasound->time.size() : 0; }

void SessionWriter::commit() {
  if (impl_->pose) impl_->pose->flush();
  if (impl_->wrench) impl_->wrench->flush();
  if (impl_->ultrasound) impl_->ultrasound->flush();
  impl_->pose.reset();
  impl_->wrench.reset();
  impl_->ultrasound.reset();
  impl_->metadata.close();
  impl_->streams.close();
  impl_->root.close();
  impl_->file.close();
  impl_->out.commit();
}

void write_session(const std::string& path, const Session& s, bool force, const FrameSupplier& frames) {
  const std::string problem = validate(s);
  if (!problem.empty()) throw RuntimeFailure(path + ": refusing to write an invalid session: " + problem);
  SessionWriter out(path, force);
  for (const auto& [name, doc] : s.metadata) out.write_metadata(name, doc);
  if (s.probe_pose) {
    const auto& p = *s.probe_pose;
    out.begin_probe_pose(p.frame, p.body, {!p.t_device.empty(), false});
    for (std::size_t i = 0; i < p.size(); ++i)
      out.add_pose(p.t[i], p.t_device.empty() ? 0.0 : p.t_device[i], p.position[i], p.orientation[i], p.status[i] != 0);
  }
  if (s.wrench) {
    const auto& w = *s.wrench;
    out.begin_wrench(w.frame, {!w.t_device.empty(), !w.sequence.empty()});
    for (std::size_t i = 0; i < w.size(); ++i)
      out.add_wrench(w.t[i], w.t_device.empty() ? 0.0 : w.t_device[i], w.sequence.empty() ? 0 : w.sequence[i],
                     w.force[i], w.torque[i]);
  }
  if (s.ultrasound) {
    const auto& u = *s.ultrasound;
    out.begin_ultrasound(u.width, u.height, u.spacing_x_m, u.spacing_y_m, u.image_to_probe, {!u.t_device.empty(), false});
    for (std::size_t i = 0; i < u.size(); ++i)
      out.add_frame(u.t[i], u.t_device.empty() ? 0.0 : u.t_device[i], frames(i));
  }
  if (s.joint_state) out.write_joint_state(*s.joint_state);
  if (s.commands) out.write_commands(*s.commands);
  out.write_annotations(s.annotations);
  out.commit();
}

FrameSupplier frames_from_session(const std::string& path, std::vector<std::size_t> indices, std::size_t batch) {
  // One reader kept open for the whole copy; a window of `batch` wanted frames at a time, each run
  // of consecutive input frames in it read with one hyperslab (a whole session copied in order is
  // read `batch` frames per read).
  struct Window {
    std::size_t first = 0, count = 0;
    std::vector<std::uint8_t> pixels;   // wanted frames first .. first + count - 1, in order
  };
  auto window = std::make_shared<Window>();
  auto wanted = std::make_shared<std::vector<std::size_t>>(std::move(indices));
  // No frames wanted (a session without images): nothing to open.
  if (wanted->empty())
    return [](std::size_t i) -> const std::uint8_t* {
      throw std::logic_error("frames_from_session: frame " + std::to_string(i) + " not listed");
    };
  auto reader = std::make_shared<SessionFrameReader>(path);
  for (std::size_t k = 0; k < wanted->size(); ++k)
    if ((*wanted)[k] >= reader->size())
      throw InputError(path, "frame " + std::to_string((*wanted)[k]) + " requested, the session has " +
                                 std::to_string(reader->size()) + " frames");
  batch = std::max<std::size_t>(batch, 1);
  return [reader, window, wanted, batch](std::size_t i) -> const std::uint8_t* {
    if (i >= wanted->size()) throw std::logic_error("frames_from_session: frame " + std::to_string(i) + " not listed");
    const std::size_t frame_bytes = static_cast<std::size_t>(reader->width()) * static_cast<std::size_t>(reader->height());
    if (i < window->first || i >= window->first + window->count) {
      window->first = i;
      window->count = std::min(wanted->size(), i + batch) - i;
      window->pixels.resize(window->count * frame_bytes);
      std::size_t k = 0;
      while (k < window->count) {
        std::size_t run = 1;
        const std::size_t start = (*wanted)[i + k];
        while (k + run < window->count && (*wanted)[i + k + run] == start + run) ++run;
        reader->read(start, run, window->pixels.data() + k * frame_bytes);
        k += run;
      }
    }
    return window->pixels.data() + (i - window->first) * frame_bytes;
  };
}

}  // namespace robus::io
