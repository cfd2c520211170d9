#pragma once
// The phantom's true rib boundary as a yardstick: how far a point on the skin is from the
// costal margin, and which side of it it lies on (figures of rib delineation and of the sweeps
// that must stay off the ribs).
#include <Eigen/Core>
#include <vector>

#include <nlohmann/json.hpp>

#include "sim/phantom.h"

namespace robus::sim {

class RibBoundaryTruth {
 public:
  explicit RibBoundaryTruth(const Phantom& phantom, double step_m = 0.0005);
  // Distance (m) from p to the true boundary curve on the skin (both arches), signed:
  // positive on the soft side (z < b(x)), negative over the ribs.
  double signed_distance(const Eigen::Vector3d& p) const;
  bool over_ribs(const Eigen::Vector3d& p) const { return phantom_.over_ribs(p.x(), p.z()); }

 private:
  const Phantom& phantom_;
  std::vector<Eigen::Vector3d> curve_;  // left arch reversed, then the right: one polyline
};

// The error report of a RIBS.json against the truth: the signed distance of every boundary
// point, their mean absolute and largest error, and the agreement of the touch classes with
// the truth (a touch is truly rib when the phantom's stiffness there is nearer k_rib).
nlohmann::json rib_delineation_error(const Phantom& phantom, const nlohmann::json& ribs);

}  // namespace robus::sim
