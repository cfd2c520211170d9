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

// Distance of a surface mesh's vertices (phantom frame, m) to the phantom's true skin (its
// skin_mesh), on the supported region: the top skin away from the cut end faces and the table
// (|z| <= half_length - end_margin_m, y >= min_height_m). Signed: positive outside the body.
struct MeshSkinError {
  std::size_t vertices = 0, supported = 0;
  double mean_abs_m = 0.0, median_abs_m = 0.0, p95_abs_m = 0.0, max_abs_m = 0.0, mean_signed_m = 0.0;
};
MeshSkinError mesh_skin_error(const Phantom& phantom, const std::vector<Eigen::Vector3d>& vertices,
                              double end_margin_m = 0.005, double min_height_m = 0.01);

// Length of a polyline (m).
double polyline_length(const std::vector<Eigen::Vector3d>& points);

}  // namespace robus::sim
