#pragma once
// Reading a planning mesh: PLY in, checked to be a manifold triangle mesh, with normals.
#include <Eigen/Geometry>
#include <optional>
#include <string>

#include "io/mesh_io.h"
#include "mesh/geodesic.h"

namespace robus::plan {

struct PlanningMesh {
  io::TriangleMesh mesh;          // with per-vertex normals (computed when the file has none)
  mesh::SurfaceMesh surface;      // the same vertices and triangles for the geodesics
};

// Throws InputError(path, ...) for unreadable files and for non-manifold meshes. With a
// `region` (a box in the mesh frame), only the faces whose centroid lies inside it are kept,
// and of those the largest edge-connected piece: planning then stays away from what the user
// leaves out (the phantom's cut ends, a table edge, a dressing).
PlanningMesh read_planning_mesh(const std::string& path,
                                const std::optional<Eigen::AlignedBox3d>& region = std::nullopt);

// The clip itself (exposed for tests): faces with centroids in the box, largest edge-connected
// component, unused vertices dropped.
io::TriangleMesh clip_mesh_to_box(const io::TriangleMesh& mesh, const Eigen::AlignedBox3d& box);

}  // namespace robus::plan
