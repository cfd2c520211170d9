#include "ribs/lateral_paths.h"

#include <algorithm>
#include <cmath>

#include "core/errors.h"

namespace robus::ribs {

const char* to_string(Side side) {
  switch (side) {
    case Side::kCentre: return "centre";
    case Side::kLeft: return "left";
    case Side::kRight: return "right";
  }
  return "?";
}

LateralPath::LateralPath(int leg, std::vector<Eigen::Vector3d> points) : leg_(leg), p_(std::move(points)) {
  if (p_.size() < 2) throw std::invalid_argument("a lateral path needs at least two points");
  arc_.assign(p_.size(), 0.0);
  for (std::size_t i = 1; i < p_.size(); ++i) {
    if (!p_[i].allFinite()) throw std::invalid_argument("a lateral path point is not finite");
    arc_[i] = arc_[i - 1] + (p_[i] - p_[i - 1]).norm();
  }
  if (!(arc_.back() > 1e-6)) throw std::invalid_argument("a lateral path has no length");
  // Phantom RAS: the patient's right is +x.
  right_at_end_ = p_.back().x() > p_.front().x();
}

Eigen::Vector3d LateralPath::at_arc(double s) const {
  s = std::clamp(s, 0.0, arc_.back());
  const auto it = std::upper_bound(arc_.begin(), arc_.end(), s);
  const std::size_t i = std::min<std::size_t>(std::max<std::ptrdiff_t>(it - arc_.begin(), 1), p_.size() - 1);
  const double seg = arc_[i] - arc_[i - 1];
  const double u = seg > 0.0 ? (s - arc_[i - 1]) / seg : 0.0;
  return (1.0 - u) * p_[i - 1] + u * p_[i];
}

double LateralPath::reach_m(Side) const { return 0.5 * arc_.back(); }

Eigen::Vector3d LateralPath::at(Side side, double offset_m) const {
  const double c = 0.5 * arc_.back();
  if (side == Side::kCentre) return at_arc(c);
  const bool toward_end = (side == Side::kRight) == right_at_end_;
  return at_arc(toward_end ? c + offset_m : c - offset_m);
}

Eigen::Vector3d LateralPath::direction(Side side, double offset_m) const {
  const Side s = side == Side::kCentre ? Side::kRight : side;
  const double h = 0.002;
  const double o = side == Side::kCentre ? 0.0 : offset_m;
  Eigen::Vector3d d = at(s, std::min(o + h, reach_m(s))) - at(s, std::max(o - h, 0.0));
  if (d.norm() < 1e-9) d = at(s, reach_m(s)) - at(s, 0.0);
  return d.normalized();
}

std::vector<LateralPath> lateral_paths_from_path_json(const nlohmann::json& doc, const std::string& name) {
  std::vector<LateralPath> out;
  const auto& wp = doc.at("waypoints");
  for (const auto& leg : doc.at("legs")) {
    if (leg.value("kind", "") != "lateral" || !leg.contains("waypoints")) continue;
    const long a = leg["waypoints"][0].get<long>(), b = leg["waypoints"][1].get<long>();
    if (a < 0 || b < a || b >= static_cast<long>(wp.size()))
      throw InputError(name, "leg " + std::to_string(leg.value("index", -1)) + " refers to waypoints outside the path");
    std::vector<Eigen::Vector3d> pts;
    for (long i = a; i <= b; ++i) {
      const auto& p = wp[static_cast<std::size_t>(i)].at("position_m");
      pts.emplace_back(p[0].get<double>(), p[1].get<double>(), p[2].get<double>());
    }
    try {
      out.emplace_back(leg.value("index", static_cast<int>(out.size())), std::move(pts));
    } catch (const std::invalid_argument& e) {
      throw InputError(name, "lateral leg " + std::to_string(leg.value("index", -1)) + ": " + e.what());
    }
  }
  // Algorithm 2 starts at the sternum: rows head to toe (phantom +z), whatever the sweep's
  // direction was.
  std::stable_sort(out.begin(), out.end(),
                   [](const LateralPath& a, const LateralPath& b) { return a.centre().z() > b.centre().z(); });
  if (out.size() < 2) throw InputError(name, "a sagittal sweep with at least two lateral legs is needed (found " +
                                                 std::to_string(out.size()) + ")");
  return out;
}

}  // namespace robus::ribs
