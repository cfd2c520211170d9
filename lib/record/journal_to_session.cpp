#include "record/journal_to_session.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <regex>

#include "record/calibration.h"

namespace robus::record {
namespace {

Eigen::Isometry3d pose_of(const RawPose& p, double units_m) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(p.orientation[0], p.orientation[1], p.orientation[2], p.orientation[3])
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(p.position[0], p.position[1], p.position[2]) * units_m;
  return T;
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

io::Session journal_to_session(const JournalContents& j, ConversionReport* report) {
  const nlohmann::json& h = j.header;
  Calibration cal = h.contains("calibration") ? calibration_from_json(h["calibration"], "journal header")
                                              : Calibration{};
  const double force_sign = cal.force_sign ? *cal.force_sign : h.value("ft_force_sign", -1.0);
  io::Session s;
  double last_t = 0.0;

  // Probe poses (sorted by host stamp: each source thread appends in order, but be safe).
  std::vector<RawPose> poses = j.poses;
  std::stable_sort(poses.begin(), poses.end(), [](const auto& a, const auto& b) { return a.t_host < b.t_host; });
  std::vector<double> valid_t;
  std::vector<Eigen::Isometry3d> valid_pose;
  if (!poses.empty()) {
    io::PoseStream p;
    p.frame = "phantom";
    p.body = "probe";
    const Eigen::Isometry3d probe_to_marker = cal.marker_to_probe.inverse();
    for (const auto& r : poses) {
      p.t.push_back(r.t_host);
      p.t_device.push_back(r.t_device);
      const bool ok = r.valid && std::isfinite(r.position[0]) && std::isfinite(r.position[1]) &&
                      std::isfinite(r.position[2]) &&
                      std::abs(std::hypot(std::hypot(r.orientation[0], r.orientation[1]),
                                          std::hypot(r.orientation[2], r.orientation[3])) - 1.0) < 1e-3;
      if (ok) {
        const Eigen::Isometry3d T = cal.tracker_to_phantom * pose_of(r, cal.tracker_units_m) * probe_to_marker;
        p.position.push_back(T.translation());
        p.orientation.push_back(Eigen::Quaterniond(T.linear()).normalized());
        p.status.push_back(1);
        valid_t.push_back(r.t_host);
        valid_pose.push_back(T);
      } else {
        p.position.push_back(Eigen::Vector3d::Zero());
        p.orientation.push_back(Eigen::Quaterniond::Identity());
        p.status.push_back(0);
      }
      last_t = std::max(last_t, r.t_host);
    }
    s.probe_pose = std::move(p);
  }

  // Wrench in the phantom frame when there is a pose to rotate it with, else in the probe frame.
  if (!j.wrenches.empty()) {
    std::vector<RawWrench> ws = j.wrenches;
    std::stable_sort(ws.begin(), ws.end(), [](const auto& a, const auto& b) { return a.t_host < b.t_host; });
    io::WrenchStream w;
    const bool in_phantom = !valid_t.empty();
    w.frame = in_phantom ? "phantom" : "probe";
    const Eigen::Matrix3d R_ps = cal.sensor_to_probe.linear();
    const Eigen::Vector3d p_ps = cal.sensor_to_probe.translation();
    std::size_t k = 0;
    for (const auto& r : ws) {
      const Eigen::Vector3d f_probe = R_ps * (force_sign * Eigen::Vector3d(r.ft[0], r.ft[1], r.ft[2]));
      const Eigen::Vector3d tau_probe = R_ps * (force_sign * Eigen::Vector3d(r.ft[3], r.ft[4], r.ft[5])) + p_ps.cross(f_probe);
      Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
      if (in_phantom) {
        while (k + 1 < valid_t.size() && valid_t[k + 1] <= r.t_host) ++k;
        if (r.t_host <= valid_t.front() || k + 1 >= valid_t.size()) {
          R = valid_pose[r.t_host <= valid_t.front() ? 0 : k].linear();
        } else {
          const double a = (r.t_host - valid_t[k]) / std::max(1e-12, valid_t[k + 1] - valid_t[k]);
          R = Eigen::Quaterniond(valid_pose[k].linear())
                  .slerp(std::clamp(a, 0.0, 1.0), Eigen::Quaterniond(valid_pose[k + 1].linear()))
                  .toRotationMatrix();
        }
      }
      w.t.push_back(r.t_host);
      w.t_device.push_back(r.t_device);
      w.sequence.push_back(r.sequence);
      w.force.push_back(R * f_probe);
      w.torque.push_back(R * tau_probe);
      last_t = std::max(last_t, r.t_host);
    }
    s.wrench = std::move(w);
  }

  // Images: one size per stream; frames of another size (a device that changed mode) are dropped
  // and counted as events so the stack stays rectangular.
  if (!j.images.empty()) {
    io::UltrasoundStream u;
    u.width = j.images.front().width;
    u.height = j.images.front().height;
    u.spacing_x_m = cal.spacing_x_m > 0 ? cal.spacing_x_m : j.images.front().spacing_x_m;
    u.spacing_y_m = cal.spacing_y_m > 0 ? cal.spacing_y_m : j.images.front().spacing_y_m;
    if (cal.image_to_probe) u.image_to_probe = *cal.image_to_probe;
    std::size_t odd = 0;
    double prev = -std::numeric_limits<double>::infinity();
    for (const auto& im : j.images) {
      if (im.width != u.width || im.height != u.height || im.t_host < prev) {
        ++odd;
        continue;
      }
      prev = im.t_host;
      u.t.push_back(im.t_host);
      u.t_device.push_back(im.t_device);
      u.pixels.insert(u.pixels.end(), im.pixels.begin(), im.pixels.end());
      last_t = std::max(last_t, im.t_host);
    }
    if (odd) s.metadata["conversion"]["images_dropped_other_size"] = odd;
    s.ultrasound = std::move(u);
  }

  for (const auto& a : j.annotations) last_t = std::max(last_t, a.t);
  s.annotations = narration_to_annotations(j.annotations, last_t);

  s.metadata["calibration"] = cal.to_json();
  if (s.ultrasound) {
    std::vector<double> m(16);
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) m[static_cast<std::size_t>(r * 4 + c)] = s.ultrasound->image_to_probe(r, c);
    s.metadata["calibration"]["image_to_probe"] = m;
    s.metadata["calibration"]["pixel_spacing_m"] = {s.ultrasound->spacing_x_m, s.ultrasound->spacing_y_m};
  }
  if (h.contains("configuration")) s.metadata["configuration"] = h["configuration"];
  if (h.contains("clock")) s.metadata["clock"] = h["clock"];
  nlohmann::json rec;
  rec["events"] = j.events;
  rec["stats"] = j.stats;
  rec["clean_stop"] = !j.stats.is_null();
  rec["journal_records"] = j.records;
  if (!j.tail_problem.empty()) rec["journal_tail"] = j.tail_problem;
  s.metadata["recording"] = rec;

  if (report) {
    report->wrench_samples = s.wrench ? s.wrench->size() : 0;
    report->pose_samples = s.probe_pose ? s.probe_pose->size() : 0;
    report->images = s.ultrasound ? s.ultrasound->size() : 0;
    report->annotations = s.annotations.size();
    report->events = j.events.size();
    report->last_t_s = last_t;
    report->clean_stop = !j.stats.is_null();
    report->tail_problem = j.tail_problem;
  }
  return s;
}

}  // namespace robus::record
