#pragma once
// One touch of the skin: the stiffness measured at a point, or why the touch failed. The rib
// delineation (rib_delineation.h) takes its sensing as a function returning this; lib/scan's
// stiffness probe (scan/stiffness_probe.h) implements it on an arm, the tests fake it.
#include <Eigen/Core>
#include <string>

namespace robus::ribs {

enum class StiffnessStatus { kOk, kNoContact, kForceLimit, kSafetyStop, kNonMonotonic, kUnreachable };
const char* to_string(StiffnessStatus status);

struct StiffnessMeasurement {
  StiffnessStatus status = StiffnessStatus::kOk;
  std::string detail;                     // why it failed
  Eigen::Vector3d point = Eigen::Vector3d::Zero();   // the touched point (phantom frame)
  double stiffness_N_per_m = 0.0;
  double r2 = 0.0;                        // of the linear fit
  double displacement_m = 0.0;            // travel along the normal over the ramp
  double duration_s = 0.0;                // arm time of the whole touch
  int samples = 0;                        // (force, displacement) pairs in the fit
  bool ok() const { return status == StiffnessStatus::kOk; }
};

}  // namespace robus::ribs
