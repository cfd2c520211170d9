#include "record/journal_to_session.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <deque>
#include <regex>

#include "core/errors.h"
#include "record/calibration.h"

namespace robus::record {
namespace {

// The journal's poses in the phantom frame: the marker pose through the calibration.
class PoseCalibration {
 public:
  explicit PoseCalibration(const Calibration& cal)
      : cal_(cal), probe_to_marker_(cal.marker_to_probe.inverse()) {}
  // The probe pose of a raw marker pose; false for a pose the tracker marked invalid (or
  // non-finite, or not a rotation).
  bool probe_pose(const RawPose& p, Eigen::Isometry3d* T) const {
    const bool ok = p.valid && std::isfinite(p.position[0]) && std::isfinite(p.position[1]) &&
                    std::isfinite(p.position[2]) &&
                    std::abs(std::hypot(std::hypot(p.orientation[0], p.orientation[1]),
                                        std::hypot(p.orientation[2], p.orientation[3])) - 1.0) < 1e-3;
    if (!ok) return false;
    Eigen::Isometry3d marker = Eigen::Isometry3d::Identity();
    marker.linear() = Eigen::Quaterniond(p.orientation[0], p.orientation[1], p.orientation[2], p.orientation[3])
                          .normalized()
                          .toRotationMatrix();
    marker.translation() = Eigen::Vector3d(p.position[0], p.position[1], p.position[2]) * cal_.tracker_units_m;
    *T = cal_.tracker_to_phantom * marker * probe_to_marker_;
    return true;
  }

 private:
  Calibration cal_;
  Eigen::Isometry3d probe_to_marker_;
};

// A second pass over the journal's valid poses, kept just ahead of the F/T samples: the probe
// orientation at any time, interpolated (slerp) between the valid poses around it and held at
// the ends. Holds two poses.
class OrientationCursor {
 public:
  OrientationCursor(const std::string& journal, const PoseCalibration& calibration)
      : reader_(journal), calibration_(calibration) {
    have_next_ = advance(&next_t_, &next_q_);
    prev_t_ = next_t_;
    prev_q_ = next_q_;
  }
  bool any() const { return have_next_ || started_; }
  // The probe orientation at host time `t`; calls come with non-decreasing `t`.
  Eigen::Quaterniond at(double t) {
    while (have_next_ && next_t_ <= t) {
      prev_t_ = next_t_;
      prev_q_ = next_q_;
      started_ = true;
      have_next_ = advance(&next_t_, &next_q_);
    }
    if (!started_ || !have_next_) return started_ ? prev_q_ : next_q_;
    const double a = (t - prev_t_) / std::max(1e-12, next_t_ - prev_t_);
    return prev_q_.slerp(std::clamp(a, 0.0, 1.0), next_q_);
  }

 private:
  // The next valid pose in time order (a sample whose stamp goes back is skipped, as the main
  // pass drops it).
  bool advance(double* t, Eigen::Quaterniond* q) {
    JournalRecord r;
    while (reader_.next(&r, record_bit(RecordType::kPose))) {
      if (r.pose.t_host < last_t_) continue;
      last_t_ = r.pose.t_host;
      Eigen::Isometry3d T;
      if (!calibration_.probe_pose(r.pose, &T)) continue;
      *t = r.pose.t_host;
      *q = Eigen::Quaterniond(T.linear());
      return true;
    }
    return false;
  }

  JournalReader reader_;
  const PoseCalibration& calibration_;
  double last_t_ = -std::numeric_limits<double>::infinity();
  bool have_next_ = false, started_ = false;
  double prev_t_ = 0.0, next_t_ = 0.0;
  Eigen::Quaterniond prev_q_ = Eigen::Quaterniond::Identity(), next_q_ = Eigen::Quaterniond::Identity();
};

// The tracker's nominal period: the mean of the last intervals between poses (a mean, not a
// median: poses that queue behind an image arrive in pairs, and a median of bunched intervals
// is far shorter than the rate).
class PeriodEstimate {
 public:
  explicit PeriodEstimate(std::size_t window) : window_(std::max<std::size_t>(window, 4)) {}
  void add(double interval) {
    if (!(interval >= 0.0) || !std::isfinite(interval)) return;
    if (intervals_.size() == window_) {
      sum_ -= intervals_.front();
      intervals_.pop_front();
    }
    intervals_.push_back(interval);
    sum_ += interval;
  }
  // 0 until enough intervals were seen to tell the rate.
  double period() const { return intervals_.size() < 8 ? 0.0 : sum_ / static_cast<double>(intervals_.size()); }

 private:
  std::size_t window_;
  std::deque<double> intervals_;
  double sum_ = 0.0;
};

// The conversion's state: the session being written and what it counted.
class StreamingConversion {
 public:
  StreamingConversion(const std::string& journal, io::SessionWriter& out, const nlohmann::json& header,
                      const ConversionOptions& options)
      : out_(out),
        options_(options),
        calibration_(header.contains("calibration") ? calibration_from_json(header["calibration"], journal)
                                                    : Calibration{}),
        poses_(calibration_),
        orientation_(journal, poses_),
        period_(options.period_window) {
    force_sign_ = calibration_.force_sign ? *calibration_.force_sign : header.value("ft_force_sign", -1.0);
  }

  void add(const RawPose& r);
  void add(const RawWrench& r);
  void add(const RawImage& r);
  void add_note(const JournalContents::Note& n) {
    notes_.push_back(n);
    last_t_ = std::max(last_t_, n.t);
  }
  void add_event(const nlohmann::json& e) { events_.push_back(e); }
  void set_stats(const nlohmann::json& s) { stats_ = s; }
  // Annotations and metadata, then the report.
  ConversionReport finish(const nlohmann::json& header, const JournalReader& reader);

 private:
  void add_invalid_pose(double t, double t_device) {
    out_.add_pose(t, t_device, Eigen::Vector3d::Zero(), Eigen::Quaterniond::Identity(), false);
    ++report_.invalid_poses;
  }
  void fill_pose_gap(const RawPose& next);

  io::SessionWriter& out_;
  const ConversionOptions& options_;
  Calibration calibration_;
  PoseCalibration poses_;
  OrientationCursor orientation_;
  PeriodEstimate period_;
  double force_sign_ = -1.0;
  double last_pose_t_ = -std::numeric_limits<double>::infinity();
  double last_pose_t_device_ = std::nan("");
  double last_wrench_t_ = -std::numeric_limits<double>::infinity();
  double last_image_t_ = -std::numeric_limits<double>::infinity();
  double last_t_ = 0.0;
  bool image_geometry_ = false;
  int width_ = 0, height_ = 0;
  double spacing_x_m_ = 0.0, spacing_y_m_ = 0.0;
  std::vector<JournalContents::Note> notes_;
  std::vector<nlohmann::json> events_;
  nlohmann::json stats_;
  ConversionReport report_;
};

// The tracker's own clock tells a dropout best (host stamps jitter with the machine's load): the
// gap is measured on it when both poses carry one, on the host clock otherwise, and the missing
// periods become INVALID entries spread evenly between the two host stamps.
double pose_interval(const RawPose& next, double last_t_host, double last_t_device) {
  return std::isfinite(next.t_device) && std::isfinite(last_t_device) ? next.t_device - last_t_device
                                                                      : next.t_host - last_t_host;
}

void StreamingConversion::fill_pose_gap(const RawPose& next) {
  const double period = period_.period();
  const double gap = pose_interval(next, last_pose_t_, last_pose_t_device_);
  if (period <= 0.0 || !(gap > options_.dropout_periods * period) || !(gap > options_.min_dropout_s)) return;
  const auto missing = static_cast<std::size_t>(std::max(0.0, std::round(gap / period) - 1.0));
  const double host_gap = next.t_host - last_pose_t_;
  for (std::size_t k = 1; k <= missing; ++k) {
    add_invalid_pose(last_pose_t_ + host_gap * static_cast<double>(k) / static_cast<double>(missing + 1), std::nan(""));
    ++report_.pose_dropout_entries;
  }
}

void StreamingConversion::add(const RawPose& r) {
  if (r.t_host < last_pose_t_) {
    ++report_.dropped_out_of_order;
    return;
  }
  if (out_.poses() == 0) {
    out_.begin_probe_pose("phantom", "probe", {true, false});
  } else {
    fill_pose_gap(r);
    period_.add(pose_interval(r, last_pose_t_, last_pose_t_device_));
  }
  Eigen::Isometry3d T;
  if (poses_.probe_pose(r, &T)) {
    out_.add_pose(r.t_host, r.t_device, T.translation(), Eigen::Quaterniond(T.linear()).normalized(), true);
  } else {
    add_invalid_pose(r.t_host, r.t_device);
  }
  last_pose_t_ = r.t_host;
  last_pose_t_device_ = r.t_device;
  last_t_ = std::max(last_t_, r.t_host);
}

// Wrench in the phantom frame when there is a pose to rotate it with, else in the probe frame.
void StreamingConversion::add(const RawWrench& r) {
  if (r.t_host < last_wrench_t_) {
    ++report_.dropped_out_of_order;
    return;
  }
  const bool in_phantom = orientation_.any();
  if (out_.wrenches() == 0) out_.begin_wrench(in_phantom ? "phantom" : "probe", {true, true});
  const Eigen::Matrix3d R_ps = calibration_.sensor_to_probe.linear();
  const Eigen::Vector3d p_ps = calibration_.sensor_to_probe.translation();
  const Eigen::Vector3d f_probe = R_ps * (force_sign_ * Eigen::Vector3d(r.ft[0], r.ft[1], r.ft[2]));
  const Eigen::Vector3d tau_probe =
      R_ps * (force_sign_ * Eigen::Vector3d(r.ft[3], r.ft[4], r.ft[5])) + p_ps.cross(f_probe);
  const Eigen::Matrix3d R = in_phantom ? orientation_.at(r.t_host).toRotationMatrix() : Eigen::Matrix3d::Identity();
  out_.add_wrench(r.t_host, r.t_device, r.sequence, R * f_probe, R * tau_probe);
  last_wrench_t_ = r.t_host;
  last_t_ = std::max(last_t_, r.t_host);
}

// Images: one size per stream; frames of another size (a device that changed mode) are dropped
// and counted so the stack stays rectangular.
void StreamingConversion::add(const RawImage& im) {
  if (!image_geometry_) {
    image_geometry_ = true;
    width_ = im.width;
    height_ = im.height;
    spacing_x_m_ = calibration_.spacing_x_m > 0 ? calibration_.spacing_x_m : im.spacing_x_m;
    spacing_y_m_ = calibration_.spacing_y_m > 0 ? calibration_.spacing_y_m : im.spacing_y_m;
    out_.begin_ultrasound(width_, height_, spacing_x_m_, spacing_y_m_,
                          calibration_.image_to_probe ? *calibration_.image_to_probe : Eigen::Matrix4d::Identity(),
                          {true, false});
  }
  if (im.width != width_ || im.height != height_ || im.t_host < last_image_t_) {
    ++report_.images_dropped_other_size;
    return;
  }
  // The journal's zlib stream is what a deflate chunk holds: stored without compressing again.
  if (!im.deflated.empty() && options_.writer.frame_deflate_level > 0)
    out_.add_deflated_frame(im.t_host, im.t_device, im.deflated.data(), im.deflated.size());
  else
    out_.add_frame(im.t_host, im.t_device, im.pixels.data());
  last_image_t_ = im.t_host;
  last_t_ = std::max(last_t_, im.t_host);
}

ConversionReport StreamingConversion::finish(const nlohmann::json& h, const JournalReader& reader) {
  const std::vector<io::Annotation> annotations = narration_to_annotations(notes_, last_t_);
  out_.write_annotations(annotations);
  nlohmann::json calibration = calibration_.to_json();
  if (image_geometry_) {
    const Eigen::Matrix4d m = calibration_.image_to_probe ? *calibration_.image_to_probe : Eigen::Matrix4d::Identity();
    std::vector<double> v(16);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) v[static_cast<std::size_t>(r * 4 + c)] = m(r, c);
    calibration["image_to_probe"] = v;
    calibration["pixel_spacing_m"] = {spacing_x_m_, spacing_y_m_};
  }
  out_.write_metadata("calibration", calibration);
  if (h.contains("configuration")) out_.write_metadata("configuration", h["configuration"]);
  if (h.contains("clock")) out_.write_metadata("clock", h["clock"]);
  out_.write_metadata("conversion", {{"pose_dropout_entries", report_.pose_dropout_entries},
                                     {"pose_invalid_entries", report_.invalid_poses},
                                     {"dropout_periods", options_.dropout_periods},
                                     {"min_dropout_s", options_.min_dropout_s},
                                     {"samples_dropped_out_of_order", report_.dropped_out_of_order},
                                     {"images_dropped_other_size", report_.images_dropped_other_size}});
  nlohmann::json rec;
  rec["events"] = events_;
  rec["stats"] = stats_;
  rec["clean_stop"] = !stats_.is_null();
  rec["journal_records"] = reader.records();
  if (!reader.tail_problem().empty()) rec["journal_tail"] = reader.tail_problem();
  out_.write_metadata("recording", rec);

  report_.wrench_samples = out_.wrenches();
  report_.pose_samples = out_.poses();
  report_.images = out_.frames();
  report_.annotations = annotations.size();
  report_.events = events_.size();
  report_.last_t_s = last_t_;
  report_.clean_stop = !stats_.is_null();
  report_.tail_problem = reader.tail_problem();
  return report_;
}

}  // namespace

std::vector<io::Annotation> narration_to_annotations(const std::vector<JournalContents::Note>& lines, double t_end) {
  static const std::regex range(R"(^\s*([A-Za-z_][A-Za-z0-9_\-]*)(?:\s+([A-Za-z_]+))?\s*:\s*(.*?)\s*$)");
  std::vector<io::Annotation> out;
  std::optional<io::Annotation> open;
  auto close = [&](double t) {
    if (!open) return;
    open->t_end = std::max(open->t_start, t);
    out.push_back(*open);
    open.reset();
  };
  for (const auto& l : lines) {
    std::string s = l.text;
    while (!s.empty() && (s.back() == '\r' || s.back() == '\n' || s.back() == ' ')) s.pop_back();
    std::smatch m;
    if (s == "end" || s == "-" || s == ".") {
      close(l.t);
    } else if (std::regex_match(s, m, range)) {
      close(l.t);
      io::Annotation a;
      a.t_start = l.t;
      a.organ = m[1];
      a.plane = m[2];
      a.text = m[3];
      open = a;
    } else if (!s.empty()) {
      out.push_back({l.t, l.t, "", "", s});
    }
  }
  close(t_end);
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.t_start < b.t_start; });
  return out;
}

ConversionReport convert_journal(const std::string& journal, const std::string& output, bool force,
                                 const ConversionOptions& options) {
  JournalReader reader(journal);
  io::SessionWriter out(output, force, options.writer);
  StreamingConversion conversion(journal, out, reader.header(), options);
  constexpr std::uint64_t kProgressBytes = 4u << 20;
  std::uint64_t next_progress = 0;
  JournalRecord r;
  while (reader.next(&r)) {
    if (options.interrupted && options.interrupted())
      throw RuntimeFailure("conversion of " + journal + " interrupted: the journal is intact (convert it with "
                           "record-freehand --recover " + journal + " -o " + output + ")");
    switch (r.type) {
      case RecordType::kPose: conversion.add(r.pose); break;
      case RecordType::kWrench: conversion.add(r.wrench); break;
      case RecordType::kImage: conversion.add(r.image); break;
      case RecordType::kAnnotation: conversion.add_note(r.note); break;
      case RecordType::kEvent: conversion.add_event(r.document); break;
      case RecordType::kStats: conversion.set_stats(r.document); break;
      case RecordType::kHeader: break;
    }
    if (options.progress && reader.position() >= next_progress) {
      options.progress(reader.position(), reader.bytes_total());
      next_progress = reader.position() + kProgressBytes;
    }
  }
  ConversionReport report = conversion.finish(reader.header(), reader);
  out.commit();
  if (options.progress) options.progress(reader.bytes_total(), reader.bytes_total());
  return report;
}

}  // namespace robus::record
