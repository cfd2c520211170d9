#pragma once
// Ground truth of the digital phantom as JSON (phantom-sim truth): frame, skin area, rib
// boundary curves, lesions, organs, vessels and the contact-stiffness field on a grid.
// Schema: schemas/phantom-truth.schema.json.
#include <nlohmann/json.hpp>

#include "sim/phantom.h"

namespace robus::sim {

struct TruthOptions {
  double grid_step_m = 0.005;      // stiffness grid spacing
  double boundary_step_m = 0.002;  // rib boundary sampling along x
};

nlohmann::json phantom_truth(const Phantom& phantom, const TruthOptions& options = {});

// Length of a polyline (m).
double polyline_length(const std::vector<Eigen::Vector3d>& points);

}  // namespace robus::sim
