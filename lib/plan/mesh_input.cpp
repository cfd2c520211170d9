#include "plan/mesh_input.h"

#include <algorithm>
#include <map>
#include <numeric>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "mesh/cloud_to_mesh.h"

namespace robus::plan {

io::TriangleMesh clip_mesh_to_box(const io::TriangleMesh& in, const Eigen::AlignedBox3d& box) {
  std::vector<int> kept;
  for (int f = 0; f < static_cast<int>(in.triangles.size()); ++f) {
    const auto& t = in.triangles[static_cast<std::size_t>(f)];
    const Eigen::Vector3d c = (in.vertices[t[0]] + in.vertices[t[1]] + in.vertices[t[2]]) / 3.0;
    if (box.contains(c)) kept.push_back(f);
  }
  // Edge-connected components of the kept faces (union-find over shared edges).
  std::vector<int> parent(kept.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  };
  std::map<std::pair<int, int>, int> edge_face;
  for (int k = 0; k < static_cast<int>(kept.size()); ++k) {
    const auto& t = in.triangles[static_cast<std::size_t>(kept[k])];
    for (int e = 0; e < 3; ++e) {
      const auto key = std::minmax(t[e], t[(e + 1) % 3]);
      const auto [it, fresh] = edge_face.emplace(key, k);
      if (!fresh) parent[find(k)] = find(it->second);
    }
  }
  std::map<int, int> size;
  for (int k = 0; k < static_cast<int>(kept.size()); ++k) ++size[find(k)];
  int best = -1, best_size = 0;
  for (const auto& [root, n] : size)
    if (n > best_size) best = root, best_size = n;
  io::TriangleMesh out;
  std::vector<int> remap(in.vertices.size(), -1);
  for (int k = 0; k < static_cast<int>(kept.size()); ++k) {
    if (find(k) != best) continue;
    Eigen::Vector3i t = in.triangles[static_cast<std::size_t>(kept[k])];
    for (int e = 0; e < 3; ++e) {
      int& r = remap[static_cast<std::size_t>(t[e])];
      if (r < 0) {
        r = static_cast<int>(out.vertices.size());
        out.vertices.push_back(in.vertices[static_cast<std::size_t>(t[e])]);
        if (in.normals.size() == in.vertices.size()) out.normals.push_back(in.normals[static_cast<std::size_t>(t[e])]);
      }
      t[e] = r;
    }
    out.triangles.push_back(t);
  }
  return out;
}

PlanningMesh read_planning_mesh(const std::string& path, const std::optional<Eigen::AlignedBox3d>& region) {
  PlanningMesh pm;
  pm.mesh = io::read_mesh_ply(path);
  if (region) {
    pm.mesh = clip_mesh_to_box(pm.mesh, *region);
    if (pm.mesh.triangles.size() < 8) throw InputError(path, "fewer than 8 faces of the mesh lie inside the --region box");
  }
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
