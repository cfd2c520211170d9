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
  if (pm.mesh.normals.size() != pm.mesh.vertices.size()) {
    pm.mesh.normals.assign(pm.mesh.vertices.size(), Eigen::Vector3d::Zero());
    for (const auto& t : pm.mesh.triangles) {
      const Eigen::Vector3d n = (pm.mesh.vertices[t[1]] - pm.mesh.vertices[t[0]]).cross(pm.mesh.vertices[t[2]] - pm.mesh.vertices[t[0]]);
      for (int k = 0; k < 3; ++k) pm.mesh.normals[t[k]] += n;
    }
    for (auto& n : pm.mesh.normals) n = n.norm() > 0 ? n.normalized() : Eigen::Vector3d::UnitY();
  }
  pm.surface.vertices = pm.mesh.vertices;
  pm.surface.triangles = pm.mesh.triangles;
  return pm;
}

}  // namespace robus::plan
