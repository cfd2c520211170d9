#include "plan/mesh_input.h"

#include "core/errors.h"
#include "mesh/cloud_to_mesh.h"

namespace robus::plan {

PlanningMesh read_planning_mesh(const std::string& path) {
  PlanningMesh pm;
  pm.mesh = io::read_mesh_ply(path);
  const auto topo = mesh::mesh_topology(pm.mesh);
  if (!topo.edge_manifold) throw InputError(path, "mesh has non-manifold edges (an edge shared by more than two faces)");
  if (!topo.vertex_manifold) throw InputError(path, "mesh has non-manifold vertices");
  if (pm.mesh.normals.size() != pm.mesh.vertices.size())
    pm.mesh.normals = io::vertex_normals(pm.mesh.vertices, pm.mesh.triangles, Eigen::Vector3d::UnitY());
  pm.surface.vertices = pm.mesh.vertices;
  pm.surface.triangles = pm.mesh.triangles;
  return pm;
}

}  // namespace robus::plan
