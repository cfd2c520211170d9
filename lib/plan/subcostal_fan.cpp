#include "plan/subcostal_fan.h"

#include <cmath>
#include <stdexcept>

#include "plan/rib_sweeps.h"

namespace robus::plan {

namespace {

// The probe frame rotated by `angle` about its own t (x): n turns toward b for a negative angle.
Eigen::Quaterniond tilted(const Eigen::Quaterniond& q, double angle) {
  return (q * Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX())).normalized();
}

// The sign of the tilt that aims the beam (-n) toward the region, judged `depth` down the beam.
double tilt_toward(const Waypoint& w, const RibRegion& region, double magnitude, double depth) {
  auto beam_distance = [&](double angle) {
    const Eigen::Vector3d n = tilted(w.orientation, angle) * Eigen::Vector3d::UnitZ();
    return region.signed_distance(w.position - depth * n);
  };
  return beam_distance(-magnitude) <= beam_distance(magnitude) ? -magnitude : magnitude;
}

struct Pivot {
  std::size_t index;  // in the input path
  int leg;
  bool at_leg_start;  // the pivot is the shared point before the leg's first own waypoint
  double face_distance_m;
};

// One pivot per lateral leg: the leg end nearer the region, when it is within the trigger.
std::vector<Pivot> find_pivots(const TransducerPath& path, const std::vector<Leg>& legs, const RibRegion& region,
                               const SubcostalFanOptions& o) {
  std::vector<Pivot> pivots;
  for (const auto& [first, last] : path.leg_waypoints) {
    if (first >= path.waypoints.size() || last >= path.waypoints.size() || last < first) continue;
    const int leg = path.waypoints[first].leg;
    if (leg < 0 || leg >= static_cast<int>(legs.size()) || legs[leg].kind != Leg::Kind::kLateral) continue;
    // build_path leaves out a leg's first sample (the previous leg's last): that is its start.
    const std::size_t start = first > 0 ? first - 1 : first;
    const double d_start = face_signed_distance(path.waypoints[start], region, o.face_half_length_m);
    const double d_end = face_signed_distance(path.waypoints[last], region, o.face_half_length_m);
    const bool use_start = d_start < d_end;
    const double d = use_start ? d_start : d_end;
    if (d < o.trigger_distance_m) pivots.push_back({use_start ? start : last, leg, use_start && first > 0, d});
  }
  return pivots;
}

}  // namespace

SubcostalFanResult add_subcostal_fans(const TransducerPath& path, const std::vector<Leg>& legs, const RibRegion& region,
                                      const SubcostalFanOptions& o) {
  if (!(o.angular_speed_rad_per_s > 0.0)) throw std::invalid_argument("the fan's angular speed must be positive");
  if (!(o.step_rad > 0.0)) throw std::invalid_argument("the fan's angle step must be positive");
  SubcostalFanResult out;
  out.path = path;
  const double magnitude = std::abs(o.tilt_rad);
  if (magnitude == 0.0 || path.waypoints.empty()) return out;
  const std::vector<Pivot> pivots = find_pivots(path, legs, region, o);
  if (pivots.empty()) return out;

  const int steps = std::max(1, static_cast<int>(std::ceil(magnitude / o.step_rad - 1e-9)));
  const double dt = magnitude / steps / o.angular_speed_rad_per_s;
  const std::size_t per_fan = 2 * static_cast<std::size_t>(steps);
  std::vector<int> pivot_of(path.waypoints.size(), -1);
  for (std::size_t k = 0; k < pivots.size(); ++k) pivot_of[pivots[k].index] = static_cast<int>(k);

  // The waypoints with the fans inserted after their pivots; new_index maps the old indices.
  TransducerPath& p = out.path;
  p.waypoints.clear();
  p.waypoints.reserve(path.waypoints.size() + pivots.size() * per_fan);
  std::vector<std::size_t> new_index(path.waypoints.size());
  double shift = 0.0;
  for (std::size_t i = 0; i < path.waypoints.size(); ++i) {
    Waypoint w = path.waypoints[i];
    w.t_s += shift;
    new_index[i] = p.waypoints.size();
    p.waypoints.push_back(w);
    if (pivot_of[i] < 0) continue;
    const Pivot& pv = pivots[pivot_of[i]];
    const double tilt = tilt_toward(w, region, magnitude, o.probe_depth_m);
    for (std::size_t j = 1; j <= per_fan; ++j) {
      const int k = j <= static_cast<std::size_t>(steps) ? static_cast<int>(j) : static_cast<int>(per_fan - j);
      Waypoint f = w;
      f.t_s = w.t_s + static_cast<double>(j) * dt;
      f.orientation = tilted(w.orientation, tilt * k / steps);
      if (f.orientation.dot(p.waypoints.back().orientation) < 0) f.orientation.coeffs() = -f.orientation.coeffs();
      f.leg = pv.leg;
      p.waypoints.push_back(f);
    }
    shift += static_cast<double>(per_fan) * dt;
    out.fans.push_back({new_index[i], pv.leg, tilt, pv.face_distance_m, static_cast<double>(per_fan) * dt});
  }
  out.added_s = shift;
  p.duration_s = path.duration_s + shift;

  // Each leg's range: a fan at the leg's start belongs to the leg (it comes before its first own
  // waypoint), a fan at its end extends it.
  for (std::size_t r = 0; r < path.leg_waypoints.size(); ++r) {
    const auto [first, last] = path.leg_waypoints[r];
    if (first >= path.waypoints.size() || last >= path.waypoints.size()) continue;
    std::size_t nf = new_index[first], nl = new_index[last];
    for (const Pivot& pv : pivots) {
      if (pv.leg != path.waypoints[first].leg) continue;
      if (pv.at_leg_start) nf = new_index[pv.index] + 1;
      else if (pv.index == last) nl += per_fan;
    }
    p.leg_waypoints[r] = {nf, nl};
  }
  return out;
}

}  // namespace robus::plan
