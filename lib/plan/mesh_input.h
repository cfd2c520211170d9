#pragma once
// Reading a planning mesh: PLY in, checked to be a manifold triangle mesh, with normals.
#include <string>

#include "io/mesh_io.h"
#include "mesh/geodesic.h"

namespace robus::plan {

struct PlanningMesh {
  io::TriangleMesh mesh;          // with per-vertex normals (computed when the file has none)
  mesh::SurfaceMesh surface;      // the same vertices and triangles for the geodesics
};

// Throws InputError(path, ...) for unreadable files and for non-manifold meshes.
PlanningMesh read_planning_mesh(const std::string& path);

}  // namespace robus::plan
