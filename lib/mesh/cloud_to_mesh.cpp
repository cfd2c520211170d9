#include "mesh/cloud_to_mesh.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numeric>

#include <open3d/geometry/BoundingVolume.h>
#include <open3d/geometry/KDTreeSearchParam.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Logging.h>
#include <open3d/utility/Random.h>

#include "core/errors.h"
#include "core/log.h"

namespace robus::mesh {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

}  // namespace

MeshTopology mesh_topology(const io::TriangleMesh& m) {
  MeshTopology topo;
  // Undirected edge -> number of incident faces.
  std::map<std::pair<int, int>, int> edges;
  for (const auto& t : m.triangles)
    for (int k = 0; k < 3; ++k) {
      int a = t[k], b = t[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      ++edges[{a, b}];
    }
  topo.edge_manifold = true;
  std::map<int, std::vector<int>> boundary_next;
  std::size_t boundary_edges = 0;
  for (const auto& [e, n] : edges) {
    if (n > 2) topo.edge_manifold = false;
    if (n == 1) {
      boundary_next[e.first].push_back(e.second);
      boundary_next[e.second].push_back(e.first);
      ++boundary_edges;
    }
  }
  topo.watertight = topo.edge_manifold && boundary_edges == 0 && !m.triangles.empty();
  // Boundary loops: connected components of the boundary-edge graph.
  std::map<int, bool> seen;
  for (const auto& [v, nb] : boundary_next) {
    if (seen[v]) continue;
    ++topo.boundary_loops;
    std::vector<int> stack{v};
    seen[v] = true;
    while (!stack.empty()) {
      const int u = stack.back();
      stack.pop_back();
      for (int w : boundary_next[u])
        if (!seen[w]) {
          seen[w] = true;
          stack.push_back(w);
        }
    }
  }
  // Components (union-find over faces through shared vertices).
  std::vector<int> parent(m.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
  std::vector<bool> used(m.vertices.size(), false);
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) used[t[k]] = true;
    parent[find(t[0])] = find(t[1]);
    parent[find(t[1])] = find(t[2]);
  }
  std::map<int, int> roots;
  for (std::size_t i = 0; i < used.size(); ++i)
    if (used[i]) roots[find(static_cast<int>(i))] = 1;
  topo.components = static_cast<int>(roots.size());
  // Vertex manifold: the faces around each vertex form a single fan (one edge-connected group).
  topo.vertex_manifold = true;
  std::vector<std::vector<int>> vf(m.vertices.size());
  for (int f = 0; f < static_cast<int>(m.triangles.size()); ++f)
    for (int k = 0; k < 3; ++k) vf[m.triangles[f][k]].push_back(f);
  for (std::size_t v = 0; v < vf.size() && topo.vertex_manifold; ++v) {
    const auto& faces = vf[v];
    if (faces.size() <= 1) continue;
    // Group the faces around v by shared edges (v, w).
    std::vector<int> group(faces.size());
    std::iota(group.begin(), group.end(), 0);
    std::function<int(int)> g = [&](int x) { return group[x] == x ? x : group[x] = g(group[x]); };
    std::map<int, int> by_other;  // other vertex of an edge through v -> face slot
    for (std::size_t i = 0; i < faces.size(); ++i) {
      const auto& t = m.triangles[faces[i]];
      for (int k = 0; k < 3; ++k) {
        const int w = t[k];
        if (w == static_cast<int>(v)) continue;
        auto it = by_other.find(w);
        if (it == by_other.end())
          by_other[w] = static_cast<int>(i);
        else
          group[g(static_cast<int>(i))] = g(it->second);
      }
    }
    int groups = 0;
    for (std::size_t i = 0; i < faces.size(); ++i) groups += g(static_cast<int>(i)) == static_cast<int>(i);
    if (groups > 1) topo.vertex_manifold = false;
  }
  return topo;
}

CloudToMeshResult cloud_to_mesh(const io::PointCloud& cloud, const CloudToMeshOptions& o, const std::string& path) {
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  open3d::utility::random::Seed(static_cast<int>(o.seed));
  const auto t_all = Clock::now();
  nlohmann::json stages;
  CloudToMeshResult result;

  auto pcd = std::make_shared<open3d::geometry::PointCloud>();
  pcd->points_.reserve(cloud.size());
  for (const auto& p : cloud.points) pcd->points_.emplace_back(p.cast<double>());
  if (cloud.has_colors())
    for (const auto& c : cloud.colors) pcd->colors_.emplace_back(c[0] / 255.0, c[1] / 255.0, c[2] / 255.0);
  const std::size_t n_input = pcd->points_.size();

  Eigen::Vector3d camera;
  if (o.camera) {
    camera = *o.camera;
  } else if (cloud.has_viewpoint) {
    camera = cloud.viewpoint_position;
  } else {
    throw InputError(path, "the cloud records no camera viewpoint: give --camera X,Y,Z");
  }

  // 1. Voxel downsample (first, so cropping and clustering work on fewer points).
  auto t0 = Clock::now();
  if (o.voxel_m > 0.0) pcd = pcd->VoxelDownSample(o.voxel_m);
  stages["downsample_s"] = since(t0);
  const std::size_t n_down = pcd->points_.size();

  // 2. Crop.
  t0 = Clock::now();
  if (o.crop_min && o.crop_max) {
    pcd = pcd->Crop(open3d::geometry::AxisAlignedBoundingBox(*o.crop_min, *o.crop_max));
  } else if (o.auto_crop) {
    if (pcd->points_.size() < 100) throw InputError(path, "too few points to find the table plane");
    auto [plane, inliers] = pcd->SegmentPlane(o.plane_distance_m, 3, 1000);
    Eigen::Vector3d n = plane.head<3>();
    double d = plane[3];
    const double len = n.norm();
    n /= len;
    d /= len;
    if (n.dot(camera) + d < 0) {  // the camera is on the positive side of the table
      n = -n;
      d = -d;
    }
    std::vector<std::size_t> keep;
    std::vector<bool> is_inlier(pcd->points_.size(), false);
    for (auto i : inliers) is_inlier[i] = true;
    for (std::size_t i = 0; i < pcd->points_.size(); ++i)
      if (!is_inlier[i] && n.dot(pcd->points_[i]) + d > o.plane_distance_m) keep.push_back(i);
    pcd = pcd->SelectByIndex(keep);
    const auto labels = pcd->ClusterDBSCAN(o.cluster_eps_m, 10, false);
    std::map<int, std::size_t> sizes;
    for (int l : labels)
      if (l >= 0) ++sizes[l];
    if (sizes.empty()) throw InputError(path, "no object found above the table plane");
    const int best = std::max_element(sizes.begin(), sizes.end(),
                                      [](const auto& a, const auto& b) { return a.second < b.second; })->first;
    std::vector<std::size_t> body;
    for (std::size_t i = 0; i < labels.size(); ++i)
      if (labels[i] == best) body.push_back(i);
    pcd = pcd->SelectByIndex(body);
    stages["table_plane"] = {n.x(), n.y(), n.z(), d};
  }
  stages["crop_s"] = since(t0);
  const std::size_t n_crop = pcd->points_.size();
  if (n_crop < 200) throw InputError(path, "only " + std::to_string(n_crop) + " points left after cropping");

  // 3. Normals toward the camera.
  t0 = Clock::now();
  pcd->EstimateNormals(open3d::geometry::KDTreeSearchParamKNN(o.knn));
  pcd->OrientNormalsTowardsCameraLocation(camera);
  stages["normals_s"] = since(t0);

  // 4. Screened Poisson.
  t0 = Clock::now();
  auto [poisson, densities] =
      open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(*pcd, static_cast<std::size_t>(o.depth), 0.0f, 1.1f,
                                                                  false, o.threads);
  stages["poisson_s"] = since(t0);
  const std::size_t n_poisson = poisson->vertices_.size();

  // 5. Prune low-density vertices.
  t0 = Clock::now();
  std::vector<double> sorted = densities;
  std::sort(sorted.begin(), sorted.end());
  const double threshold =
      sorted.empty() ? 0.0 : sorted[static_cast<std::size_t>(o.density_quantile * (sorted.size() - 1))];
  std::vector<bool> low(densities.size());
  for (std::size_t i = 0; i < densities.size(); ++i) low[i] = densities[i] < threshold;
  poisson->RemoveVerticesByMask(low);
  stages["prune_s"] = since(t0);
  stages["density_threshold"] = threshold;

  // 6. Clean-up: duplicates, degenerates, non-manifold edges and vertices, largest component.
  t0 = Clock::now();
  poisson->RemoveDuplicatedVertices();
  poisson->RemoveDuplicatedTriangles();
  poisson->RemoveDegenerateTriangles();
  poisson->RemoveNonManifoldEdges();
  for (int pass = 0; pass < 5; ++pass) {
    const auto bad = poisson->GetNonManifoldVertices();
    if (bad.empty()) break;
    std::vector<bool> mask(poisson->vertices_.size(), false);
    for (int v : bad) mask[static_cast<std::size_t>(v)] = true;
    poisson->RemoveVerticesByMask(mask);
    poisson->RemoveNonManifoldEdges();
  }
  {
    auto [cluster, count, area] = poisson->ClusterConnectedTriangles();
    (void)area;
    if (!count.empty()) {
      const int largest = static_cast<int>(std::max_element(count.begin(), count.end()) - count.begin());
      std::vector<bool> drop(cluster.size());
      for (std::size_t i = 0; i < cluster.size(); ++i) drop[i] = cluster[i] != largest;
      poisson->RemoveTrianglesByMask(drop);
      poisson->RemoveUnreferencedVertices();
    }
  }
  poisson->ComputeVertexNormals();
  stages["cleanup_s"] = since(t0);

  io::TriangleMesh& m = result.mesh;
  m.vertices = poisson->vertices_;
  m.normals = poisson->vertex_normals_;
  for (const auto& t : poisson->triangles_) m.triangles.emplace_back(t[0], t[1], t[2]);
  if (m.triangles.empty()) throw InputError(path, "the reconstruction left no triangles (cloud too sparse?)");
  // Orient the mesh toward the camera: most normals should face it.
  double facing = 0.0;
  for (std::size_t i = 0; i < m.vertices.size(); ++i) facing += m.normals[i].dot((camera - m.vertices[i]).normalized());
  if (facing < 0) {
    for (auto& n : m.normals) n = -n;
    for (auto& t : m.triangles) std::swap(t[1], t[2]);
  }

  const MeshTopology topo = mesh_topology(m);
  double area = 0.0;
  for (const auto& t : m.triangles)
    area += 0.5 * (m.vertices[t[1]] - m.vertices[t[0]]).cross(m.vertices[t[2]] - m.vertices[t[0]]).norm();
  nlohmann::json& r = result.report;
  r["vertices"] = m.vertices.size();
  r["triangles"] = m.triangles.size();
  r["components"] = topo.components;
  r["boundary_loops"] = topo.boundary_loops;
  r["edge_manifold"] = topo.edge_manifold;
  r["vertex_manifold"] = topo.vertex_manifold;
  r["watertight"] = topo.watertight;
  r["area_m2"] = area;
  r["points"] = {{"input", n_input}, {"downsampled", n_down}, {"cropped", n_crop}};
  r["poisson_vertices"] = n_poisson;
  r["camera_m"] = {camera.x(), camera.y(), camera.z()};
  r["options"] = {{"voxel_m", o.voxel_m}, {"knn", o.knn}, {"depth", o.depth}, {"density_quantile", o.density_quantile},
                  {"auto_crop", o.auto_crop && !(o.crop_min && o.crop_max)}};
  r["stages"] = stages;
  r["seconds"] = since(t_all);
  return result;
}

}  // namespace robus::mesh
