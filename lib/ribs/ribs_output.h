#pragma once
// RIBS.json (schemas/ribs.schema.json) and the stiffness map picture of a rib delineation.
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "mesh/surface_query.h"
#include "ribs/lateral_paths.h"
#include "ribs/rib_delineation.h"

namespace robus::ribs {

// `inputs` is recorded as given (file names, options); provenance is added by the caller.
nlohmann::json ribs_json(const RibDelineation& result, const std::vector<LateralPath>& rows,
                         const RibDelineationOptions& options, const nlohmann::json& inputs);

// The mesh from above with the lateral paths, every touch coloured by its stiffness (rib
// points ringed black, failed ones crossed) and the boundary points joined in red, with a
// colour bar, like the paper's figure of measured stiffnesses.
cv::Mat render_stiffness_map(const mesh::MeshSurface& surface, const RibDelineation& result,
                             const std::vector<LateralPath>& rows, const std::string& title);

}  // namespace robus::ribs
