#include "mesh/cloud_to_mesh.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <numeric>

#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Logging.h>
#include <pcl/common/io.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/crop_box.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/ransac.h>
#include <pcl/sample_consensus/sac_model_plane.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>

#include "core/errors.h"
#include "core/log.h"

namespace robus::mesh {
namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// PCL's plane model with the sampler seeded by --seed (PCL seeds it with a fixed 12345).
class SeededPlaneModel : public pcl::SampleConsensusModelPlane<pcl::PointXYZ> {
 public:
  SeededPlaneModel(const pcl::PointCloud<pcl::PointXYZ>::ConstPtr& cloud, unsigned seed)
      : pcl::SampleConsensusModelPlane<pcl::PointXYZ>(cloud, false) {
    rng_alg_.seed(seed);
  }
};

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
  pcl::console::setVerbosityLevel(pcl::console::L_ALWAYS);
  const auto t_all = Clock::now();
  nlohmann::json stages;
  CloudToMeshResult result;

  Eigen::Vector3d camera;
  if (o.camera) {
    camera = *o.camera;
  } else if (cloud.has_viewpoint) {
    camera = cloud.viewpoint_position;
  } else {
    throw InputError(path, "the cloud records no camera viewpoint: give --camera X,Y,Z");
  }

  // The cloud stages run on PCL's types (crop box, voxel grid, RANSAC plane, Euclidean clusters,
  // statistical outliers, kNN normals toward the viewpoint); only the screened Poisson solve and
  // its mesh clean-up are Open3D's.
  using Cloud = pcl::PointCloud<pcl::PointXYZ>;
  auto pc = std::make_shared<Cloud>();
  pc->resize(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) (*pc)[i].getVector3fMap() = cloud.points[i];
  pc->width = static_cast<std::uint32_t>(pc->size());
  pc->height = 1;
  pc->is_dense = true;
  const std::size_t n_input = pc->size();

  // 1. Crop box (before downsampling: it only removes points), then voxel grid.
  auto t0 = Clock::now();
  const bool box = o.crop_min && o.crop_max;
  if (box) {
    pcl::CropBox<pcl::PointXYZ> crop;
    crop.setMin(Eigen::Vector4f(float(o.crop_min->x()), float(o.crop_min->y()), float(o.crop_min->z()), 1.0f));
    crop.setMax(Eigen::Vector4f(float(o.crop_max->x()), float(o.crop_max->y()), float(o.crop_max->z()), 1.0f));
    crop.setInputCloud(pc);
    auto out = std::make_shared<Cloud>();
    crop.filter(*out);
    pc = out;
  }
  stages["box_s"] = since(t0);
  t0 = Clock::now();
  if (o.voxel_m > 0.0 && !pc->empty()) {
    pcl::VoxelGrid<pcl::PointXYZ> grid;
    grid.setLeafSize(float(o.voxel_m), float(o.voxel_m), float(o.voxel_m));
    grid.setInputCloud(pc);
    auto out = std::make_shared<Cloud>();
    grid.filter(*out);
    if (out->empty()) throw InputError(path, "the voxel grid left no points (voxel too small for the cloud's extent?)");
    pc = out;
  }
  stages["downsample_s"] = since(t0);
  const std::size_t n_down = pc->size();

  // 2. Automatic crop: the table plane (RANSAC), the points on the camera's side of it, the largest
  // Euclidean cluster.
  t0 = Clock::now();
  if (!box && o.auto_crop) {
    if (pc->size() < 100) throw InputError(path, "too few points to find the table plane");
    auto model = std::make_shared<SeededPlaneModel>(pc, static_cast<unsigned>(o.seed));
    pcl::RandomSampleConsensus<pcl::PointXYZ> ransac(model, o.plane_distance_m);
    ransac.setMaxIterations(1000);
    ransac.setNumberOfThreads(1);
    if (!ransac.computeModel()) throw InputError(path, "no table plane found");
    pcl::Indices inliers;
    ransac.getInliers(inliers);
    Eigen::VectorXf coeffs;
    ransac.getModelCoefficients(coeffs);
    Eigen::VectorXf refined = coeffs;
    model->optimizeModelCoefficients(inliers, coeffs, refined);  // least squares on the inliers
    Eigen::Vector3d n = refined.head<3>().cast<double>();
    double d = refined[3];
    const double len = n.norm();
    if (!(len > 0.0)) throw InputError(path, "degenerate table plane");
    n /= len;
    d /= len;
    if (n.dot(camera) + d < 0) {  // the camera is on the positive side of the table
      n = -n;
      d = -d;
    }
    auto above = std::make_shared<Cloud>();
    above->reserve(pc->size());
    for (const auto& p : *pc)
      if (n.dot(p.getVector3fMap().cast<double>()) + d > o.plane_distance_m) above->push_back(p);
    if (above->empty()) throw InputError(path, "no object found above the table plane");
    auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
    tree->setInputCloud(above);
    std::vector<pcl::PointIndices> clusters;
    pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
    ec.setClusterTolerance(o.cluster_eps_m);
    ec.setMinClusterSize(10);
    ec.setMaxClusterSize(std::numeric_limits<int>::max());
    ec.setSearchMethod(tree);
    ec.setInputCloud(above);
    ec.extract(clusters);  // largest first
    if (clusters.empty()) throw InputError(path, "no object found above the table plane");
    auto body = std::make_shared<Cloud>();
    pcl::copyPointCloud(*above, clusters.front(), *body);
    pc = body;
    stages["table_plane"] = {n.x(), n.y(), n.z(), d};
    stages["clusters"] = clusters.size();
  }
  stages["crop_s"] = since(t0);
  const std::size_t n_crop = pc->size();

  // 3. Statistical outliers (stereo speckle): mean distance to the k nearest neighbours more than
  // `outlier_std` standard deviations above the cloud's mean.
  t0 = Clock::now();
  if (o.outlier_k > 0 && pc->size() > static_cast<std::size_t>(o.outlier_k)) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setMeanK(o.outlier_k);
    sor.setStddevMulThresh(o.outlier_std);
    sor.setInputCloud(pc);
    auto out = std::make_shared<Cloud>();
    sor.filter(*out);
    pc = out;
  }
  stages["outliers_s"] = since(t0);
  const std::size_t n_inliers = pc->size();
  if (n_inliers < 200) throw InputError(path, "only " + std::to_string(n_inliers) + " points left after cropping");

  // 4. kNN normals, flipped toward the camera.
  t0 = Clock::now();
  pcl::PointCloud<pcl::Normal> normals;
  {
    pcl::NormalEstimation<pcl::PointXYZ, pcl::Normal> ne;
    ne.setInputCloud(pc);
    ne.setSearchMethod(std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>());
    ne.setKSearch(o.knn);
    ne.setViewPoint(float(camera.x()), float(camera.y()), float(camera.z()));
    ne.compute(normals);
  }
  auto pcd = std::make_shared<open3d::geometry::PointCloud>();
  pcd->points_.reserve(pc->size());
  pcd->normals_.reserve(pc->size());
  for (std::size_t i = 0; i < pc->size(); ++i) {
    const Eigen::Vector3f nv = normals[i].getNormalVector3fMap();
    if (!nv.allFinite()) continue;  // too few neighbours
    pcd->points_.emplace_back((*pc)[i].getVector3fMap().cast<double>());
    pcd->normals_.emplace_back(nv.cast<double>());
  }
  stages["normals_s"] = since(t0);

  // 5. Screened Poisson (Open3D: PCL's Poisson gives no per-vertex densities).
  t0 = Clock::now();
  auto [poisson, densities] =
      open3d::geometry::TriangleMesh::CreateFromPointCloudPoisson(*pcd, static_cast<std::size_t>(o.depth), 0.0f, 1.1f,
                                                                  false, o.threads);
  stages["poisson_s"] = since(t0);
  const std::size_t n_poisson = poisson->vertices_.size();

  // 6. Prune low-density vertices.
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

  // 7. Clean-up: duplicates, degenerates, non-manifold edges and vertices, largest component.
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
  r["points"] = {{"input", n_input}, {"downsampled", n_down}, {"cropped", n_crop}, {"inliers", n_inliers},
                 {"with_normals", pcd->points_.size()}};
  r["poisson_vertices"] = n_poisson;
  r["camera_m"] = {camera.x(), camera.y(), camera.z()};
  r["options"] = {{"voxel_m", o.voxel_m}, {"knn", o.knn}, {"depth", o.depth}, {"density_quantile", o.density_quantile},
                  {"outlier_k", o.outlier_k}, {"outlier_std", o.outlier_std},
                  {"auto_crop", o.auto_crop && !(o.crop_min && o.crop_max)}};
  r["stages"] = stages;
  r["seconds"] = since(t_all);
  return result;
}

}  // namespace robus::mesh
