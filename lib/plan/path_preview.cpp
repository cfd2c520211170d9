#include "plan/path_preview.h"

#include <algorithm>
#include <numeric>

#include <opencv2/imgproc.hpp>

namespace robus::plan {

namespace {
constexpr double kFanPreviewDepthM = 0.06;
}  // namespace

cv::Point MeshTopView::project(const Eigen::Vector3d& p) const {
  return cv::Point(static_cast<int>(std::lround(margin + (hi.x() - p.x()) * px_per_m)),
                   static_cast<int>(std::lround(top + margin + (hi.z() - p.z()) * px_per_m)));
}

MeshTopView render_mesh_top_view(const mesh::MeshSurface& s, double px_per_m, int top) {
  const auto& V = s.vertices();
  const auto& T = s.triangles();
  Eigen::Vector3d lo = V[0], hi = V[0];
  for (const auto& v : V) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
  }
  MeshTopView view;
  view.hi = hi;
  view.px_per_m = px_per_m;
  view.top = top;
  const int w = static_cast<int>((hi.x() - lo.x()) * px_per_m) + 2 * view.margin;
  const int h = static_cast<int>((hi.z() - lo.z()) * px_per_m) + 2 * view.margin + top;
  view.image = cv::Mat(h, w, CV_8UC3, cv::Scalar(240, 240, 240));
  // Painter's order by height so the top surface is drawn last.
  std::vector<int> order(T.size());
  std::iota(order.begin(), order.end(), 0);
  auto height = [&](int f) { return V[T[f][0]].y() + V[T[f][1]].y() + V[T[f][2]].y(); };
  std::sort(order.begin(), order.end(), [&](int a, int b) { return height(a) < height(b); });
  const Eigen::Vector3d light = Eigen::Vector3d(-0.3, 1.0, 0.4).normalized();
  for (int f : order) {
    const auto& t = T[f];
    Eigen::Vector3d n = (V[t[1]] - V[t[0]]).cross(V[t[2]] - V[t[0]]);
    if (n.norm() == 0) continue;
    n.normalize();
    if (n.y() < 0) continue;  // facing away from the viewer
    const double shade = 0.3 + 0.7 * std::max(0.0, n.dot(light));
    const cv::Point pts[3] = {view.project(V[t[0]]), view.project(V[t[1]]), view.project(V[t[2]])};
    cv::fillConvexPoly(view.image, pts, 3, cv::Scalar(200 * shade, 200 * shade, 205 * shade), cv::LINE_8);
  }
  return view;
}

cv::Mat render_path_preview(const mesh::MeshSurface& s, const std::vector<Leg>& legs, const TransducerPath& path,
                            const std::string& title, double px_per_m,
                            const std::vector<Eigen::Vector3d>& boundary) {
  MeshTopView view = render_mesh_top_view(s, px_per_m);
  cv::Mat& img = view.image;
  const int w = img.cols, h = img.rows;
  auto P = [&](const Eigen::Vector3d& p) { return view.project(p); };
  for (std::size_t li = 0; li < legs.size(); ++li) {
    const auto& pts = legs[li].path.points;
    std::vector<cv::Point> poly;
    for (const auto& p : pts) poly.push_back(P(p));
    const cv::Scalar col = legs[li].kind == Leg::Kind::kLateral ? cv::Scalar(200, 90, 20) : cv::Scalar(0, 140, 255);
    cv::polylines(img, poly, false, col, 2, cv::LINE_AA);
  }
  if (boundary.size() >= 2) {
    std::vector<cv::Point> poly;
    for (const auto& p : boundary) poly.push_back(P(p));
    cv::polylines(img, poly, false, cv::Scalar(30, 30, 220), 2, cv::LINE_AA);
    for (const auto& q : poly) cv::circle(img, q, 4, cv::Scalar(30, 30, 220), cv::FILLED, cv::LINE_AA);
  }
  bool fans = false;
  if (!path.waypoints.empty()) {
    cv::circle(img, P(path.waypoints.front().position), 6, cv::Scalar(40, 180, 40), cv::FILLED, cv::LINE_AA);
    // Fans (the probe rocking in place, plan/subcostal_fan.h): where the beam is 6 cm deep.
    for (std::size_t i = 1; i < path.waypoints.size(); ++i) {
      const Waypoint& wpt = path.waypoints[i];
      if (wpt.position != path.waypoints[i - 1].position) continue;
      const Eigen::Vector3d beam = -(wpt.orientation * Eigen::Vector3d::UnitZ());
      cv::line(img, P(wpt.position), P(wpt.position + kFanPreviewDepthM * beam), cv::Scalar(200, 40, 200), 1, cv::LINE_AA);
      fans = true;
    }
    // Transducer footprints every ~5 cm: the face's long axis t.
    double next = 0.0;
    for (const auto& wpt : path.waypoints) {
      if (wpt.t_s < next) continue;
      next = wpt.t_s + 5.0;
      const Eigen::Vector3d t = wpt.orientation.toRotationMatrix().col(0);
      cv::line(img, P(wpt.position - 0.02 * t), P(wpt.position + 0.02 * t), cv::Scalar(60, 60, 60), 1, cv::LINE_AA);
    }
  }
  cv::putText(img, title, {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "R", {6, h / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 2, cv::LINE_AA);
  cv::putText(img, "L", {w - 20, h / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 2, cv::LINE_AA);
  if (boundary.size() >= 2)
    cv::putText(img, "red: rib boundary", {10, h - 24}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {30, 30, 220}, 1, cv::LINE_AA);
  cv::putText(img, "blue: lateral legs, orange: connecting legs, green: start, grey: probe face",
              {10, h - 8}, cv::FONT_HERSHEY_SIMPLEX, 0.38, {0, 0, 0}, 1, cv::LINE_AA);
  if (fans)
    cv::putText(img, "magenta: fans, the beam 6 cm deep", {w - 230, h - 24}, cv::FONT_HERSHEY_SIMPLEX, 0.38,
                {200, 40, 200}, 1, cv::LINE_AA);
  return img;
}

}  // namespace robus::plan
