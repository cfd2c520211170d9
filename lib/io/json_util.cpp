#include "io/json_util.h"

namespace robus::io {

nlohmann::json json_vector(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

nlohmann::json json_vectors(const std::vector<Eigen::Vector3d>& points) {
  // array() rather than a default json, which would print as null for an empty list.
  nlohmann::json a = nlohmann::json::array();
  for (const auto& p : points) a.push_back(json_vector(p));
  return a;
}

}  // namespace robus::io
