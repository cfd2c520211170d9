#include "sim/rib_truth.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "mesh/surface_query.h"

namespace robus::sim {

RibBoundaryTruth::RibBoundaryTruth(const Phantom& phantom, double step_m) : phantom_(phantom) {
  auto left = phantom.rib_boundary(false, step_m);
  const auto right = phantom.rib_boundary(true, step_m);
  std::reverse(left.begin(), left.end());
  curve_ = left;
  curve_.insert(curve_.end(), right.begin() + (right.empty() ? 0 : 1), right.end());
}

double RibBoundaryTruth::signed_distance(const Eigen::Vector3d& p) const {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < curve_.size(); ++i) {
    const Eigen::Vector3d a = curve_[i - 1], d = curve_[i] - a;
    const double u = std::clamp(d.squaredNorm() > 0 ? (p - a).dot(d) / d.squaredNorm() : 0.0, 0.0, 1.0);
    best = std::min(best, (a + u * d - p).norm());
  }
  return over_ribs(p) ? -best : best;
}

nlohmann::json rib_delineation_error(const Phantom& phantom, const nlohmann::json& ribs) {
  const RibBoundaryTruth truth(phantom);
  nlohmann::json points = nlohmann::json::array();
  double sum = 0.0, worst = 0.0;
  int n = 0;
  for (const char* side : {"left", "right"}) {
    for (const auto& q : ribs.at("boundary").at(side)) {
      const Eigen::Vector3d p(q[0].get<double>(), q[1].get<double>(), q[2].get<double>());
      const double d = truth.signed_distance(p);
      points.push_back({{"side", side}, {"position_m", q}, {"signed_distance_m", d}});
      sum += std::abs(d);
      worst = std::max(worst, std::abs(d));
      ++n;
    }
  }
  const double k_rib = phantom.options().k_rib;
  int agree = 0, classified = 0;
  for (const auto& m : ribs.at("measurements")) {
    const std::string cls = m.at("class").get<std::string>();
    if (cls == "failed") continue;
    const auto& q = m.at("position_m");
    const double x = q[0].get<double>(), z = q[2].get<double>();
    const double k = phantom.contact_stiffness(x, z), ks = phantom.soft_stiffness(x, z);
    const bool rib = k - ks > 0.5 * (k_rib - ks);
    ++classified;
    agree += (cls == "rib") == rib;
  }
  return {{"boundary_points", points},
          {"boundary_point_count", n},
          {"mean_abs_error_m", n ? nlohmann::json(sum / n) : nlohmann::json()},
          {"max_abs_error_m", n ? nlohmann::json(worst) : nlohmann::json()},
          {"classified_touches", classified},
          {"touches_agreeing_with_truth", agree},
          {"probe_count", ribs.value("probe_count", 0)},
          {"failed_count", ribs.value("failed_count", 0)},
          {"probing_time_s", ribs.value("probing_time_s", 0.0)},
          {"strategy", ribs.value("strategy", "")}};
}

}  // namespace robus::sim
