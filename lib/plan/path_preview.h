#pragma once
// A picture of a mesh seen from above (+y, the phantom's anterior) with a transducer path on it.
#include <opencv2/core.hpp>

#include "mesh/surface_query.h"
#include "plan/serpentine.h"

namespace robus::plan {

// Patient's right (+x) on the image's left, head (+z) up; lateral legs blue, connecting legs
// orange, the start green; `title` at the top; `boundary` (e.g. the rib boundary) in red.
cv::Mat render_path_preview(const mesh::MeshSurface& surface, const std::vector<Leg>& legs,
                            const TransducerPath& path, const std::string& title, double px_per_m = 2000.0,
                            const std::vector<Eigen::Vector3d>& boundary = {});

}  // namespace robus::plan
