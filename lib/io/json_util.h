#pragma once
// Small helpers for writing geometry into JSON reports and truth files, so that every output
// spells a vector the same way.
#include <Eigen/Core>
#include <vector>

#include <nlohmann/json.hpp>

namespace robus::io {

// A 3-vector as the JSON array [x, y, z]; the doubles are stored as they are (nlohmann writes
// them with round-trip precision, so reading the array back gives the same values bit for bit).
nlohmann::json json_vector(const Eigen::Vector3d& v);

// A list of 3-vectors (a polyline, a point set) as [[x, y, z], ...]; [] when `points` is empty.
nlohmann::json json_vectors(const std::vector<Eigen::Vector3d>& points);

}  // namespace robus::io
