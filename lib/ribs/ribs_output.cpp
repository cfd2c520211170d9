#include "ribs/ribs_output.h"

#include <algorithm>
#include <cmath>

#include <opencv2/imgproc.hpp>

#include "io/json_util.h"
#include "plan/path_preview.h"

namespace robus::ribs {

namespace {

nlohmann::json side_json(const RowSide& s) {
  nlohmann::json j = {{"status", to_string(s.status)}, {"probes", s.probes}};
  if (s.status == RowSide::Status::kBoundary) {
    j["boundary_m"] = io::json_vector(s.boundary);
    j["boundary_offset_m"] = s.boundary_offset_m;
    j["bracket_m"] = {s.soft_offset_m, s.rib_offset_m};
  } else {
    j["boundary_m"] = nullptr;
    j["boundary_offset_m"] = nullptr;
    j["bracket_m"] = nullptr;
  }
  if (!s.note.empty()) j["note"] = s.note;
  return j;
}

nlohmann::json opt_number(const std::optional<double>& v) { return v ? nlohmann::json(*v) : nlohmann::json(); }

}  // namespace

nlohmann::json ribs_json(const RibDelineation& r, const std::vector<LateralPath>& rows,
                         const RibDelineationOptions& o, const nlohmann::json& inputs) {
  nlohmann::json meas = nlohmann::json::array();
  for (const auto& m : r.measurements) {
    nlohmann::json j = {{"index", m.index},
                        {"row", m.row},
                        {"leg", m.leg},
                        {"side", to_string(m.side)},
                        {"offset_m", m.offset_m},
                        {"position_m", io::json_vector(m.position)},
                        {"normal", io::json_vector(m.normal)},
                        {"class", to_string(m.cls)},
                        {"status", to_string(m.measurement.status)},
                        {"duration_s", m.measurement.duration_s}};
    if (m.measurement.ok()) {
      j["stiffness_N_per_m"] = m.measurement.stiffness_N_per_m;
      j["r2"] = m.measurement.r2;
      j["displacement_m"] = m.measurement.displacement_m;
    } else {
      j["stiffness_N_per_m"] = nullptr;
      j["r2"] = nullptr;
      j["detail"] = m.measurement.detail;
    }
    meas.push_back(j);
  }
  nlohmann::json row_list = nlohmann::json::array();
  for (const auto& row : r.rows) {
    nlohmann::json j = {{"row", row.row}, {"leg", row.leg}, {"centre_m", io::json_vector(row.centre)},
                        {"centre_class", row.centre_class ? to_string(*row.centre_class) : "not_measured"},
                        {"left", side_json(row.left)}, {"right", side_json(row.right)}};
    row_list.push_back(j);
  }
  nlohmann::json left = nlohmann::json::array(), right = nlohmann::json::array(), centres = nlohmann::json::array();
  for (const auto& p : r.left) left.push_back(io::json_vector(p));
  for (const auto& p : r.right) right.push_back(io::json_vector(p));
  for (const auto& row : rows) centres.push_back(io::json_vector(row.centre()));
  nlohmann::json notes = r.notes;
  return {{"format", "robus-ribs"},
          {"format_version", "1.0"},
          {"frame", "phantom RAS (+x patient right, +y anterior, +z head), m"},
          {"inputs", inputs},
          {"strategy", to_string(r.strategy)},
          {"ratio", o.ratio},
          {"step_m", o.step_m},
          {"resolution_m", o.strategy == Strategy::kBisect ? o.resolution_m : o.step_m},
          {"k_rib_N_per_m", opt_number(r.k_rib)},
          {"k_soft_N_per_m", opt_number(r.k_soft)},
          {"threshold_N_per_m", r.k_rib ? nlohmann::json(o.ratio * *r.k_rib) : nlohmann::json()},
          {"measurements", meas},
          {"rows", row_list},
          {"boundary", {{"left", left}, {"right", right}, {"start_m", r.start ? io::json_vector(*r.start) : nlohmann::json()}}},
          {"lateral_centres", centres},
          {"probe_count", r.probe_count},
          {"failed_count", r.failed_count},
          {"probing_time_s", r.probing_time_s},
          {"complete", r.complete},
          {"notes", notes}};
}

cv::Mat render_stiffness_map(const mesh::MeshSurface& surface, const RibDelineation& r,
                             const std::vector<LateralPath>& rows, const std::string& title) {
  const int bar_h = 60;
  plan::MeshTopView view = plan::render_mesh_top_view(surface, 2000.0, 40);
  cv::Mat img;
  cv::copyMakeBorder(view.image, img, 0, bar_h, 0, 0, cv::BORDER_CONSTANT, cv::Scalar(240, 240, 240));
  auto P = [&](const Eigen::Vector3d& p) { return view.project(p); };
  for (const auto& row : rows) {
    std::vector<cv::Point> poly;
    for (const auto& p : row.points()) poly.push_back(P(p));
    cv::polylines(img, poly, false, cv::Scalar(150, 150, 150), 1, cv::LINE_AA);
  }
  // Stiffness colours on a log scale between the softest and the stiffest touch.
  double kmin = 1e30, kmax = 0.0;
  for (const auto& m : r.measurements)
    if (m.measurement.ok()) {
      kmin = std::min(kmin, m.measurement.stiffness_N_per_m);
      kmax = std::max(kmax, m.measurement.stiffness_N_per_m);
    }
  if (!(kmax > kmin)) kmin = 0.5 * kmax, kmax = std::max(1.0, 2.0 * kmax);
  cv::Mat ramp(1, 256, CV_8UC1);
  for (int i = 0; i < 256; ++i) ramp.at<std::uint8_t>(0, i) = static_cast<std::uint8_t>(i);
  cv::Mat lut;
  cv::applyColorMap(ramp, lut, cv::COLORMAP_VIRIDIS);
  auto colour = [&](double k) {
    const double u = std::clamp(std::log(k / kmin) / std::log(kmax / kmin), 0.0, 1.0);
    const auto c = lut.at<cv::Vec3b>(0, static_cast<int>(std::lround(255 * u)));
    return cv::Scalar(c[0], c[1], c[2]);
  };
  // The boundary: left chain (outer to inner), the start (the first soft centre, where both
  // chains begin), right chain (inner to outer).
  std::vector<cv::Point> chain;
  for (auto it = r.left.rbegin(); it != r.left.rend(); ++it) chain.push_back(P(*it));
  if (r.start) chain.push_back(P(*r.start));
  for (const auto& p : r.right) chain.push_back(P(p));
  if (chain.size() >= 2) cv::polylines(img, chain, false, cv::Scalar(30, 30, 220), 2, cv::LINE_AA);
  for (const auto& m : r.measurements) {
    const cv::Point c = P(m.position);
    if (!m.measurement.ok()) {
      cv::drawMarker(img, c, cv::Scalar(90, 90, 90), cv::MARKER_TILTED_CROSS, 10, 2, cv::LINE_AA);
      continue;
    }
    cv::circle(img, c, 5, colour(m.measurement.stiffness_N_per_m), cv::FILLED, cv::LINE_AA);
    if (m.cls == PointClass::kRib) cv::circle(img, c, 6, cv::Scalar(0, 0, 0), 2, cv::LINE_AA);
  }
  for (const auto* side : {&r.left, &r.right})
    for (const auto& p : *side) cv::circle(img, P(p), 8, cv::Scalar(30, 30, 220), 2, cv::LINE_AA);
  // Colour bar.
  const int x0 = 40, x1 = std::max(x0 + 100, img.cols - 40), y0 = img.rows - bar_h + 12;
  for (int x = x0; x < x1; ++x) {
    const double u = static_cast<double>(x - x0) / (x1 - x0 - 1);
    const auto cc = lut.at<cv::Vec3b>(0, static_cast<int>(std::lround(255 * u)));
    cv::line(img, {x, y0}, {x, y0 + 12}, cv::Scalar(cc[0], cc[1], cc[2]));
  }
  char label[64];
  std::snprintf(label, sizeof label, "%.0f N/m", kmin);
  cv::putText(img, label, {x0, y0 + 28}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  std::snprintf(label, sizeof label, "%.0f N/m", kmax);
  cv::putText(img, label, {x1 - 70, y0 + 28}, cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "stiffness (log scale); black ring: rib; x: failed touch; red: rib boundary", {x0, y0 + 44},
              cv::FONT_HERSHEY_SIMPLEX, 0.4, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, title, {10, 25}, cv::FONT_HERSHEY_SIMPLEX, 0.55, {0, 0, 0}, 1, cv::LINE_AA);
  cv::putText(img, "R", {6, view.image.rows / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 2, cv::LINE_AA);
  cv::putText(img, "L", {img.cols - 20, view.image.rows / 2}, cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 0, 0}, 2, cv::LINE_AA);
  return img;
}

}  // namespace robus::ribs
