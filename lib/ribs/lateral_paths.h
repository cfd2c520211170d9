#pragma once
// The lateral paths of a sagittal sweep as Algorithm 2 walks them: each lateral leg of a
// PATH.json as a polyline on the skin, its centre point (half its arc length) and points at a
// given arc-length offset from the centre toward the patient's left or right.
#include <Eigen/Core>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

namespace robus::ribs {

enum class Side { kCentre, kLeft, kRight };
const char* to_string(Side side);

class LateralPath {
 public:
  // `points` in order along the leg (at least two, finite, not all equal).
  LateralPath(int leg, std::vector<Eigen::Vector3d> points);

  int leg() const { return leg_; }
  double length_m() const { return arc_.back(); }
  // Arc length available from the centre toward one side (to the end of the path).
  double reach_m(Side side) const;
  Eigen::Vector3d centre() const { return at(Side::kCentre, 0.0); }
  // The point `offset_m` of arc length from the centre toward `side` (clamped to the end).
  Eigen::Vector3d at(Side side, double offset_m) const;
  // Unit direction of the path at that point, pointing away from the centre (for kCentre:
  // toward the patient's right).
  Eigen::Vector3d direction(Side side, double offset_m) const;
  const std::vector<Eigen::Vector3d>& points() const { return p_; }

 private:
  Eigen::Vector3d at_arc(double s) const;
  int leg_;
  std::vector<Eigen::Vector3d> p_;
  std::vector<double> arc_;
  bool right_at_end_;  // the patient's right (+x) is at the last point
};

// The lateral legs of a sagittal PATH.json, head to toe (by the phantom z of their centres). Throws
// InputError(path_name, ...) when the document has no lateral legs or they are degenerate.
std::vector<LateralPath> lateral_paths_from_path_json(const nlohmann::json& doc, const std::string& path_name);

}  // namespace robus::ribs
