#include "sim/preview.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

namespace robus::sim {

cv::Point2d map_pixel(const Phantom& ph, const MapView& v, double x, double z) {
  const auto& o = ph.options();
  return {v.margin_px + (o.half_width_right * 1.02 - x) * v.px_per_m,
          v.margin_px + (o.half_length - z) * v.px_per_m};
}

cv::Mat render_phantom_map(const Phantom& ph, const MapView& v) {
  const auto& o = ph.options();
  const int w = static_cast<int>((o.half_width_right * 1.02 + o.half_width_left * 1.02) * v.px_per_m) + 2 * v.margin_px;
  const int h = static_cast<int>(2.0 * o.half_length * v.px_per_m) + 2 * v.margin_px + 30;
  cv::Mat img(h, w, CV_8UC3, cv::Scalar(235, 235, 235));
  const Eigen::Vector3d light = Eigen::Vector3d(-0.3, 1.0, 0.4).normalized();
  const double bone_depth = o.skin_to_bone + o.rib_radius;
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const double x = o.half_width_right * 1.02 - (c - v.margin_px) / v.px_per_m;
      const double z = o.half_length - (r - v.margin_px) / v.px_per_m;
      if (!ph.in_footprint(x, z)) continue;
      const Eigen::Vector3d n = ph.skin_normal(x, z);
      const double shade = 0.35 + 0.65 * std::max(0.0, n.dot(light));
      cv::Vec3d col(150, 175, 225);  // skin tone (BGR)
      if (ph.over_ribs(x, z)) col = cv::Vec3d(200, 180, 160);
      const Eigen::Vector3d p(x, ph.skin_height(x, z) - bone_depth, z);
      const Tissue t = ph.tissue_at_depth(p, bone_depth);
      if (t == Tissue::kRib || t == Tissue::kSternum) col = cv::Vec3d(245, 245, 245);
      img.at<cv::Vec3b>(r, c) = cv::Vec3b(static_cast<uchar>(col[0] * shade), static_cast<uchar>(col[1] * shade),
                                          static_cast<uchar>(col[2] * shade));
    }
  }
  auto P = [&](double x, double z) {
    const cv::Point2d p = map_pixel(ph, v, x, z);
    return cv::Point(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
  };
  // Organ outlines (projection on the x-z plane; yaw is about +y).
  for (const auto& e : ph.organs()) {
    std::vector<cv::Point> pts;
    for (int i = 0; i < 72; ++i) {
      const double a = 2.0 * M_PI * i / 72.0;
      const double lx = e.semi_axes.x() * std::cos(a), lz = e.semi_axes.z() * std::sin(a);
      const double c = std::cos(e.yaw), s = std::sin(e.yaw);
      pts.push_back(P(e.center.x() + c * lx + s * lz, e.center.z() - s * lx + c * lz));
    }
    cv::polylines(img, pts, true, cv::Scalar(60, 110, 60), 1, cv::LINE_AA);
    cv::putText(img, e.name, P(e.center.x() + 0.01, e.center.z()) + cv::Point(-20, 0), cv::FONT_HERSHEY_SIMPLEX,
                0.38, cv::Scalar(40, 80, 40), 1, cv::LINE_AA);
  }
  for (const auto& vs : ph.vessels()) {
    cv::line(img, P(vs.x + vs.radius, vs.z0), P(vs.x + vs.radius, vs.z1), cv::Scalar(80, 80, 200), 1, cv::LINE_AA);
    cv::line(img, P(vs.x - vs.radius, vs.z0), P(vs.x - vs.radius, vs.z1), cv::Scalar(80, 80, 200), 1, cv::LINE_AA);
  }
  for (const auto& l : ph.lesions()) {
    const cv::Scalar col = l.kind == "echogenic" ? cv::Scalar(0, 200, 255)
                           : l.kind == "cyst"    ? cv::Scalar(40, 40, 40)
                                                 : cv::Scalar(140, 60, 140);
    cv::circle(img, P(l.center.x(), l.center.z()), static_cast<int>(0.5 * l.diameter * v.px_per_m), col, cv::FILLED,
               cv::LINE_AA);
  }
  for (bool right : {false, true}) {
    const auto b = ph.rib_boundary(right, 0.002);
    std::vector<cv::Point> pts;
    for (const auto& p : b) pts.push_back(P(p.x(), p.z()));
    cv::polylines(img, pts, false, cv::Scalar(30, 30, 220), 2, cv::LINE_AA);
  }
  cv::putText(img, "R", {8, h / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {0, 0, 0}, 2, cv::LINE_AA);
  cv::putText(img, "L", {w - 24, h / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.7, {0, 0, 0}, 2, cv::LINE_AA);
  cv::putText(img, "head", {w / 2 - 20, 24}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "red: costal margin (rib boundary); white: bone; yellow: 20 mm echogenic lesion",
              {8, h - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
  return img;
}

void draw_probe(cv::Mat& map, const Phantom& ph, const MapView& v, const Eigen::Isometry3d& pose,
                double face_length_m, const cv::Scalar& colour) {
  const Eigen::Vector3d c = pose.translation(), t = pose.linear().col(0);
  const Eigen::Vector3d a = c - 0.5 * face_length_m * t, b = c + 0.5 * face_length_m * t;
  cv::line(map, map_pixel(ph, v, a.x(), a.z()), map_pixel(ph, v, b.x(), b.z()), colour, 4, cv::LINE_AA);
  cv::circle(map, map_pixel(ph, v, c.x(), c.z()), 4, colour, cv::FILLED, cv::LINE_AA);
}

cv::Mat compose_preview(const cv::Mat& map, const cv::Mat& frame, const std::string& caption) {
  cv::Mat grey;
  const double scale = static_cast<double>(map.rows - 40) / frame.rows;
  cv::resize(frame, grey, cv::Size(), scale, scale, cv::INTER_LINEAR);
  cv::Mat colour;
  cv::cvtColor(grey, colour, cv::COLOR_GRAY2BGR);
  cv::Mat out(map.rows, map.cols + colour.cols + 20, CV_8UC3, cv::Scalar(235, 235, 235));
  map.copyTo(out(cv::Rect(0, 0, map.cols, map.rows)));
  colour.copyTo(out(cv::Rect(map.cols + 10, 10, colour.cols, colour.rows)));
  cv::putText(out, caption, {map.cols + 14, map.rows - 12}, cv::FONT_HERSHEY_SIMPLEX, 0.42, {0, 0, 0}, 1, cv::LINE_AA);
  return out;
}

}  // namespace robus::sim
