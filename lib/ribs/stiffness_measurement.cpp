#include "ribs/stiffness_measurement.h"

namespace robus::ribs {

const char* to_string(StiffnessStatus s) {
  switch (s) {
    case StiffnessStatus::kOk: return "ok";
    case StiffnessStatus::kNoContact: return "no_contact";
    case StiffnessStatus::kForceLimit: return "force_limit";
    case StiffnessStatus::kSafetyStop: return "safety_stop";
    case StiffnessStatus::kNonMonotonic: return "non_monotonic";
    case StiffnessStatus::kUnreachable: return "unreachable";
  }
  return "?";
}

}  // namespace robus::ribs
