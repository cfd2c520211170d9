#pragma once
// A picture of a mesh seen from above (+y, the phantom's anterior) with a transducer path on it.
#include <opencv2/core.hpp>

#include "mesh/surface_query.h"
#include "plan/serpentine.h"

namespace robus::plan {

// The shaded mesh seen from above (+y): patient's right (+x) on the image's left, head (+z) up,
// with `top` pixels left free for a title. project() maps a mesh-frame point to the image.
struct MeshTopView {
  cv::Mat image;
  Eigen::Vector3d hi = Eigen::Vector3d::Zero();
  double px_per_m = 2000.0;
  int margin = 30, top = 40;
  cv::Point project(const Eigen::Vector3d& p) const;
};
MeshTopView render_mesh_top_view(const mesh::MeshSurface& surface, double px_per_m = 2000.0, int top = 40);

// Patient's right (+x) on the image's left, head (+z) up; lateral legs blue, connecting legs
// orange, the start green; `title` at the top; `boundary` (e.g. the rib boundary) in red.
cv::Mat render_path_preview(const mesh::MeshSurface& surface, const std::vector<Leg>& legs,
                            const TransducerPath& path, const std::string& title, double px_per_m = 2000.0,
                            const std::vector<Eigen::Vector3d>& boundary = {});

}  // namespace robus::plan
