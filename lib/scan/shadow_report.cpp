#include "scan/shadow_report.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "plan/rib_sweeps.h"
#include "volume/compounding.h"
#include "volume/pose_interpolation.h"

namespace robus::scan {

namespace {

cv::Mat panel(const std::uint8_t* frame, int w, int h, const std::vector<std::uint8_t>& shadow,
              const std::vector<std::uint8_t>* truth, const std::string& label) {
  cv::Mat grey(h, w, CV_8UC1, const_cast<std::uint8_t*>(frame));
  cv::Mat bgr;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  for (int r = 0; r < h; ++r)
    for (int c = 0; c < w; ++c)
      if (shadow[static_cast<std::size_t>(r) * w + c]) {
        auto& px = bgr.at<cv::Vec3b>(r, c);
        px = cv::Vec3b(static_cast<uchar>(px[0] / 2), static_cast<uchar>(px[1] / 2), static_cast<uchar>(110 + px[2] / 2));
      }
  if (truth) {
    cv::Mat t(h, w, CV_8UC1, const_cast<std::uint8_t*>(truth->data()));
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(t.clone(), contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::drawContours(bgr, contours, -1, cv::Scalar(255, 230, 0), 1, cv::LINE_8);
  }
  cv::putText(bgr, label, {4, h - 6}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {255, 255, 255}, 1, cv::LINE_AA);
  return bgr;
}

}  // namespace

ShadowReport measure_shadows(const io::Session& s, const std::string& path, const ShadowReportOptions& o) {
  if (!s.ultrasound || s.ultrasound->size() == 0) throw InputError(path, "has no ultrasound frames");
  const auto& us = *s.ultrasound;
  const int W = us.width, H = us.height;
  const bool need_pose = o.truth || !o.near.empty();
  if (need_pose && (!s.probe_pose || s.probe_pose->size() < 2))
    throw InputError(path, "has no probe_pose stream (the truth and the frame selection need the probe pose)");
  // The imaged area: the known probe's fan when the calibration is that probe's, else the
  // footprint of the frames (pixels non-zero in >= 5 % of them; an area dark in almost every
  // frame, e.g. beneath a rib the whole sweep stays over, then falls out of it).
  if (o.truth && (!o.truth_source || !o.probe))
    throw std::logic_error("measure_shadows: the truth needs a ShadowTruth and its KnownProbe");
  double calibration_error = std::numeric_limits<double>::infinity();
  const bool known = o.probe && o.probe->matches(us, &calibration_error);
  if (o.truth && !known)
    throw InputError(path, "the shadow truth needs frames of " + o.probe->name() +
                               "; this image calibration differs (by " + std::to_string(calibration_error) + " m)");
  std::vector<std::uint8_t> mask;
  if (known) {
    mask = o.probe->fan_mask();
  } else {
    std::vector<const std::uint8_t*> all;
    for (std::size_t i = 0; i < us.size(); ++i) all.push_back(us.frame(i));
    mask = volume::footprint_mask(all, W, H);
  }
  const image::FanGeometry fan = image::estimate_fan(mask, W, H);
  volume::PoseSamples ps;
  if (need_pose) {
    ps.t = s.probe_pose->t;
    ps.position = s.probe_pose->position;
    ps.orientation = s.probe_pose->orientation;
    ps.valid = s.probe_pose->status;
  }

  ShadowReport rep;
  rep.frames_total = us.size();
  rep.fan_source = known ? o.probe->name() + "'s fan" : "the footprint of the frames";
  if (o.truth) rep.truth_definition = o.truth_source->definition();
  std::vector<std::uint8_t> truth_shadow, truth_fan;
  rep.fan_is_curvilinear = fan.valid;
  std::vector<std::uint8_t> shadow;
  for (std::size_t i = 0; i < us.size(); ++i) {
    const double t = us.t[i];
    if (t < o.t_from_s || t > o.t_to_s) {
      ++rep.frames_outside_selection;
      continue;
    }
    if (volume::frame_is_empty(us.frame(i), W, H, mask)) {
      ++rep.frames_empty;
      continue;
    }
    volume::InterpolatedPose ip;
    if (need_pose) {
      ip = volume::interpolate_pose(ps, t);
      if (ip.status != volume::PoseStatus::kOk ||
          (!o.near.empty() && plan::polyline_distance(o.near, ip.position) > o.within_m)) {
        ++rep.frames_outside_selection;
        continue;
      }
    }
    const auto st = image::detect_acoustic_shadow(us.frame(i), W, H, mask, o.detect, &shadow, &fan);
    FrameShadow f;
    f.index = i;
    f.t_s = t;
    f.fraction = st.fraction();
    rep.imaged_pixels += st.imaged_pixels;
    rep.shadow_pixels += st.shadow_pixels;
    if (f.fraction >= 0.01) ++rep.frames_with_shadow;
    if (o.truth) {
      Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
      pose.linear() = ip.orientation.normalized().toRotationMatrix();
      pose.translation() = ip.position;
      o.truth_source->frame_truth(pose, us, truth_shadow, truth_fan);
      long n_truth = 0, n_fan = 0;
      for (std::size_t k = 0; k < mask.size(); ++k) {
        if (!mask[k] || !truth_fan[k]) continue;
        const bool a = shadow[k] != 0, b = truth_shadow[k] != 0;
        ++n_fan;
        n_truth += b;
        rep.true_positive += a && b;
        rep.false_positive += a && !b;
        rep.false_negative += !a && b;
      }
      rep.truth_pixels += n_truth;
      rep.truth_imaged_pixels += n_fan;
      f.truth_fraction = n_fan > 0 ? static_cast<double>(n_truth) / n_fan : 0.0;
    }
    rep.frames.push_back(f);
  }
  rep.frames_used = rep.frames.size();

  // The picture: the most shadowed frames (in time order), the measure tinted red, the truth outlined.
  if (o.picture_frames > 0 && !rep.frames.empty()) {
    std::vector<FrameShadow> top = rep.frames;
    std::stable_sort(top.begin(), top.end(), [](const FrameShadow& a, const FrameShadow& b) { return a.fraction > b.fraction; });
    top.resize(std::min<std::size_t>(top.size(), static_cast<std::size_t>(o.picture_frames)));
    std::sort(top.begin(), top.end(), [](const FrameShadow& a, const FrameShadow& b) { return a.index < b.index; });
    std::vector<cv::Mat> panels;
    for (const auto& f : top) {
      image::detect_acoustic_shadow(us.frame(f.index), W, H, mask, o.detect, &shadow, &fan);
      bool with_truth = false;
      if (o.truth) {
        const auto ip = volume::interpolate_pose(ps, f.t_s);
        Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
        pose.linear() = ip.orientation.normalized().toRotationMatrix();
        pose.translation() = ip.position;
        o.truth_source->frame_truth(pose, us, truth_shadow, truth_fan);
        with_truth = true;
      }
      char label[96];
      std::snprintf(label, sizeof label, "#%zu t=%.1fs %.0f%%", f.index, f.t_s, 100.0 * f.fraction);
      panels.push_back(panel(us.frame(f.index), W, H, shadow, with_truth ? &truth_shadow : nullptr, label));
    }
    cv::hconcat(panels, rep.picture);
  }
  return rep;
}

nlohmann::json shadow_report_json(const ShadowReport& r, const ShadowReportOptions& o) {
  double mean_frame = 0.0;
  for (const auto& f : r.frames) mean_frame += f.fraction;
  if (!r.frames.empty()) mean_frame /= static_cast<double>(r.frames.size());
  nlohmann::json frames = nlohmann::json::array();
  for (const auto& f : r.frames) {
    nlohmann::json e = {{"index", f.index}, {"t_s", f.t_s}, {"fraction", f.fraction}};
    if (f.truth_fraction >= 0) e["truth_fraction"] = f.truth_fraction;
    frames.push_back(e);
  }
  nlohmann::json j = {
      {"format", "robus-shadow-report"},
      {"format_version", "1.0"},
      {"definition",
       "along each beam (the fan's radial lines, or the columns of a linear image) a sample is shadowed when a strong "
       "reflector (grey >= bright_level) lies above it on the beam and the beam's running mean stays below dark_level "
       "from just beneath the reflector down to it, in a dark run that reaches the end of the beam or is at least "
       "min_run_px long; a pixel takes the value of its nearest beam; fractions are of the imaged area (beams with an "
       "echo) of the frames with an image"},
      {"options",
       {{"bright_level", o.detect.bright_level},
        {"dark_level", o.detect.dark_level},
        {"smoothing_px", o.detect.smoothing_px},
        {"max_gap_px", o.detect.max_gap_px},
        {"min_run_px", o.detect.min_run_px},
        {"near_points", o.near.size()},
        {"within_m", o.near.empty() ? nlohmann::json() : nlohmann::json(o.within_m)},
        {"t_from_s", std::isfinite(o.t_from_s) ? nlohmann::json(o.t_from_s) : nlohmann::json()},
        {"t_to_s", std::isfinite(o.t_to_s) ? nlohmann::json(o.t_to_s) : nlohmann::json()}}},
      {"imaged_area", r.fan_source},
      {"beams", r.fan_is_curvilinear ? "radial lines of the fan (estimated from the imaged area)" : "image columns"},
      {"frames_total", r.frames_total},
      {"frames_empty", r.frames_empty},
      {"frames_outside_selection", r.frames_outside_selection},
      {"frames_used", r.frames_used},
      {"imaged_pixels", r.imaged_pixels},
      {"shadow_pixels", r.shadow_pixels},
      {"shadow_fraction", r.fraction()},
      {"mean_frame_fraction", mean_frame},
      {"frames_with_shadow", r.frames_with_shadow},
      {"frames", frames}};
  if (o.truth) {
    const double tp = static_cast<double>(r.true_positive);
    const auto ratio = [](double a, double b) { return b > 0 ? nlohmann::json(a / b) : nlohmann::json(); };
    j["truth"] = {{"definition", r.truth_definition},
                  {"shadow_pixels", r.truth_pixels},
                  {"imaged_pixels", r.truth_imaged_pixels},
                  {"shadow_fraction", r.truth_fraction()},
                  {"precision", ratio(tp, tp + r.false_positive)},
                  {"recall", ratio(tp, tp + r.false_negative)},
                  {"dice", ratio(2 * tp, 2 * tp + r.false_positive + r.false_negative)}};
  } else {
    j["truth"] = nullptr;
  }
  return j;
}

}  // namespace robus::scan
