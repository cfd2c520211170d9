#include "mesh/cloud_to_mesh.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <numeric>

#include <omp.h>
#include <open3d/geometry/PointCloud.h>
#include <open3d/geometry/TriangleMesh.h>
#include <open3d/utility/Logging.h>
#include <pcl/console/print.h>
#include <pcl/features/normal_3d.h>
#include <pcl/filters/crop_box.h>
#include <pcl/filters/radius_outlier_removal.h>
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

using Point = pcl::PointXYZ;
using Cloud = pcl::PointCloud<Point>;

std::shared_ptr<Cloud> make_cloud(std::size_t n) {
  auto c = std::make_shared<Cloud>();
  c->reserve(n);
  return c;
}

std::shared_ptr<Cloud> select(const Cloud& in, const std::vector<bool>& keep) {
  auto out = make_cloud(in.size());
  for (std::size_t i = 0; i < in.size(); ++i)
    if (keep[i]) out->push_back(in[i]);
  return out;
}

// PCL's voxel grid (the centroid of each occupied leaf), with the leaves anchored at the cloud's
// own corner (its bounding box's minimum less half a leaf, as Open3D anchors them) instead of at
// the frame's origin: the downsampled cloud then does not depend on where the frame's origin is
// (a cloud moved into the phantom frame by stereo-cloud --transform gives the same points, moved).
// On the phantom clouds the layout decides where Poisson's density falls below the pruning
// quantile on the steep, sparsely sampled flanks: the frame-aligned layout opened a 12-vertex hole
// there in the 664x500 cloud. PCL also refuses (returning the input unchanged) a grid of more
// than 2^31 leaves over the bounding box, so that a cloud with a few far points would not be
// downsampled at all: such a cloud is cut into slabs along x at leaf boundaries, each gridded
// alone, which gives the same leaves as one grid.
std::shared_ptr<Cloud> voxel_grid(const Cloud& in, float leaf) {
  Eigen::Array3f lo = Eigen::Array3f::Constant(std::numeric_limits<float>::max()), hi = -lo;
  for (const auto& p : in) {
    lo = lo.min(p.getArray3fMap());
    hi = hi.max(p.getArray3fMap());
  }
  const Eigen::Array3f origin = lo - 0.5f * leaf;
  auto moved = make_cloud(in.size());
  for (const auto& p : in) {
    Point q;
    q.getArray3fMap() = p.getArray3fMap() - origin;
    moved->push_back(q);
  }
  auto grid_of = [leaf](const std::shared_ptr<Cloud>& c) {
    pcl::VoxelGrid<Point> grid;
    grid.setLeafSize(leaf, leaf, leaf);
    grid.setInputCloud(c);
    auto out = make_cloud(c->size());
    grid.filter(*out);
    return out;
  };
  // Leaves per axis as PCL counts them, in 64 bits (their product is what overflows).
  const float inv = 1.0f / leaf;
  auto cells = [inv](float extent) { return static_cast<std::int64_t>(extent * inv) + 1; };
  const Eigen::Array3f extent = hi - lo;
  const std::int64_t ny = cells(extent.y()), nz = cells(extent.z());
  const std::int64_t limit = std::numeric_limits<std::int32_t>::max();
  std::shared_ptr<Cloud> out;
  if (cells(extent.x()) * ny * nz <= limit) {
    out = grid_of(moved);
  } else {
    if (ny * nz > limit / 4) throw std::runtime_error("cloud too large for the voxel grid");
    // Slabs of `width` leaves by the x leaf index, computed in float as PCL computes it.
    const std::int64_t width = limit / (ny * nz) - 2;
    std::map<std::int64_t, std::shared_ptr<Cloud>> slabs;
    for (const auto& p : *moved) {
      auto& s = slabs[static_cast<std::int64_t>(std::floor(p.x * inv)) / width];
      if (!s) s = make_cloud(0);
      s->push_back(p);
    }
    out = make_cloud(in.size());
    for (const auto& [k, s] : slabs) *out += *grid_of(s);
  }
  for (auto& p : *out) p.getArray3fMap() += origin;
  return out;
}

// PCL's plane model with its sampler seeded by --seed (PCL seeds it with a fixed 12345).
class SeededPlaneModel : public pcl::SampleConsensusModelPlane<Point> {
 public:
  SeededPlaneModel(const Cloud::ConstPtr& cloud, unsigned seed) : pcl::SampleConsensusModelPlane<Point>(cloud, false) {
    rng_alg_.seed(seed);
  }
};

// The largest density-connected cluster, as DBSCAN defines it, from PCL's parts: the core points
// (at least `min_points` points, itself included, within `eps`: PCL's radius outlier removal),
// their Euclidean clusters (PCL's, tolerance `eps`), and the largest cluster's border points (not
// core, within `eps` of one of its core points). PCL's Euclidean clustering alone is not that: it
// chains sparse stereo speckle, 2 to 15 points within 8 mm where the skin has about 36, onto the
// body, and Poisson turns those trails into holes in the skin after density pruning.
std::vector<bool> largest_dense_cluster(const std::shared_ptr<Cloud>& pc, double eps, int min_points,
                                        std::size_t* cores, std::size_t* clusters_found) {
  std::vector<bool> core(pc->size(), false);
  {
    pcl::RadiusOutlierRemoval<Point> ror;
    ror.setInputCloud(pc);
    ror.setRadiusSearch(eps);
    ror.setMinNeighborsInRadius(min_points - 1);  // PCL counts the neighbours without the point
    pcl::Indices kept;
    ror.filter(kept);
    for (auto i : kept) core[static_cast<std::size_t>(i)] = true;
    *cores = kept.size();
  }
  std::vector<bool> body(pc->size(), false);
  *clusters_found = 0;
  if (*cores == 0) return body;
  auto core_indices = std::make_shared<pcl::Indices>();
  for (std::size_t i = 0; i < core.size(); ++i)
    if (core[i]) core_indices->push_back(static_cast<pcl::index_t>(i));
  std::vector<pcl::PointIndices> clusters;
  pcl::EuclideanClusterExtraction<Point> ec;
  ec.setClusterTolerance(eps);
  ec.setMinClusterSize(1);
  ec.setMaxClusterSize(std::numeric_limits<int>::max());
  ec.setSearchMethod(std::make_shared<pcl::search::KdTree<Point>>());
  ec.setInputCloud(pc);
  ec.setIndices(core_indices);
  ec.extract(clusters);  // largest first
  *clusters_found = clusters.size();
  for (auto i : clusters.front().indices) body[static_cast<std::size_t>(i)] = true;
  pcl::search::KdTree<Point> tree;
  tree.setInputCloud(pc);
  pcl::Indices nb;
  std::vector<float> d2;
  for (std::size_t i = 0; i < pc->size(); ++i) {
    if (core[i]) continue;
    tree.radiusSearch((*pc)[i], eps, nb, d2);
    for (auto j : nb)
      if (core[static_cast<std::size_t>(j)] && body[static_cast<std::size_t>(j)]) {
        body[i] = true;
        break;
      }
  }
  // A border point never extends the cluster: the loop reads `body` at core points only.
  return body;
}

// Every OpenMP region of the stages (Open3D's Poisson solver and mesh clean-up, PCL's) runs on
// `n` threads while it lives: with one, no team spins waiting for a core another process holds.
class OmpThreads {
 public:
  explicit OmpThreads(int n) : saved_(omp_get_max_threads()) {
    if (n > 0) omp_set_num_threads(n);
  }
  ~OmpThreads() { omp_set_num_threads(saved_); }
  OmpThreads(const OmpThreads&) = delete;
  OmpThreads& operator=(const OmpThreads&) = delete;

 private:
  int saved_;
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

namespace {
std::shared_ptr<Cloud> to_pcl(const std::vector<Eigen::Vector3f>& points) {
  auto c = make_cloud(points.size());
  for (const auto& p : points) c->push_back(Point(p.x(), p.y(), p.z()));
  return c;
}
}  // namespace

std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& points, double leaf_m) {
  std::vector<Eigen::Vector3f> out;
  if (points.empty()) return out;
  const auto grid = voxel_grid(*to_pcl(points), static_cast<float>(leaf_m));
  for (const auto& p : *grid) out.push_back(p.getVector3fMap());
  return out;
}

std::vector<bool> largest_dbscan_cluster(const std::vector<Eigen::Vector3f>& points, double eps_m, int min_points) {
  std::size_t cores = 0, clusters = 0;
  return largest_dense_cluster(to_pcl(points), eps_m, min_points, &cores, &clusters);
}

CloudToMeshResult cloud_to_mesh(const io::PointCloud& cloud, const CloudToMeshOptions& o, const std::string& path) {
  open3d::utility::SetVerbosityLevel(open3d::utility::VerbosityLevel::Error);
  pcl::console::setVerbosityLevel(pcl::console::L_ERROR);
  const OmpThreads omp_threads(o.threads);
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

  // The cloud stages run on PCL's types; Open3D gets the oriented points for Poisson.
  auto pc = make_cloud(cloud.size());
  for (const auto& p : cloud.points) pc->push_back(Point(p.x(), p.y(), p.z()));
  pc->is_dense = true;  // the reader keeps finite points only
  nlohmann::json points = {{"input", pc->size()}};

  // 1. Voxel grid (first, so cropping and clustering work on fewer points).
  auto t0 = Clock::now();
  if (o.voxel_m > 0.0 && !pc->empty()) {
    try {
      pc = voxel_grid(*pc, static_cast<float>(o.voxel_m));
    } catch (const std::runtime_error&) {
      throw InputError(path, "the cloud spans too far for a voxel grid of " + std::to_string(o.voxel_m) +
                                 " m: crop it or give a larger --voxel");
    }
  }
  stages["downsample_s"] = since(t0);
  points["downsampled"] = pc->size();

  // 2. Crop: the box, or the table plane (RANSAC), the points on the camera's side of it and the
  // largest density-connected cluster.
  t0 = Clock::now();
  if (o.crop_min && o.crop_max) {
    pcl::CropBox<Point> crop;
    crop.setMin(Eigen::Vector4f(o.crop_min->x(), o.crop_min->y(), o.crop_min->z(), 1.0f));
    crop.setMax(Eigen::Vector4f(o.crop_max->x(), o.crop_max->y(), o.crop_max->z(), 1.0f));
    crop.setInputCloud(pc);
    auto out = make_cloud(pc->size());
    crop.filter(*out);
    pc = out;
  } else if (o.auto_crop) {
    if (pc->size() < 100) throw InputError(path, "too few points to find the table plane");
    auto model = std::make_shared<SeededPlaneModel>(pc, static_cast<unsigned>(o.seed));
    pcl::RandomSampleConsensus<Point> ransac(model, o.plane_distance_m);
    ransac.setMaxIterations(1000);
    if (!ransac.computeModel()) throw InputError(path, "no table plane found");
    pcl::Indices inliers;
    ransac.getInliers(inliers);
    Eigen::VectorXf sample_plane, plane;
    ransac.getModelCoefficients(sample_plane);
    // Least squares on the sample's inliers, then the inliers of that plane.
    model->optimizeModelCoefficients(inliers, sample_plane, plane);
    model->selectWithinDistance(plane, o.plane_distance_m, inliers);
    Eigen::Vector3d n = plane.head<3>().cast<double>();
    double d = plane[3];
    const double len = n.norm();
    if (!(len > 0.0)) throw InputError(path, "no table plane found (degenerate fit)");
    n /= len;
    d /= len;
    if (n.dot(camera) + d < 0) {  // the camera is on the positive side of the table
      n = -n;
      d = -d;
    }
    std::vector<bool> above(pc->size(), true);
    for (auto i : inliers) above[static_cast<std::size_t>(i)] = false;
    for (std::size_t i = 0; i < pc->size(); ++i)
      above[i] = above[i] && n.dot((*pc)[i].getVector3fMap().cast<double>()) + d > o.plane_distance_m;
    pc = select(*pc, above);
    points["above_table"] = pc->size();
    std::size_t cores = 0, clusters = 0;
    const auto body = largest_dense_cluster(pc, o.cluster_eps_m, o.cluster_min_points, &cores, &clusters);
    if (clusters == 0) throw InputError(path, "no object found above the table plane");
    pc = select(*pc, body);
    points["core"] = cores;
    stages["table_plane"] = {n.x(), n.y(), n.z(), d};
    stages["clusters"] = clusters;
  }
  stages["crop_s"] = since(t0);
  const std::size_t n_crop = pc->size();
  points["cropped"] = n_crop;
  if (n_crop < 200) throw InputError(path, "only " + std::to_string(n_crop) + " points left after cropping");

  // 3. Normals of the k nearest neighbours' plane, flipped toward the camera.
  t0 = Clock::now();
  pcl::PointCloud<pcl::Normal> normals;
  {
    pcl::NormalEstimation<Point, pcl::Normal> ne;
    ne.setInputCloud(pc);
    ne.setSearchMethod(std::make_shared<pcl::search::KdTree<Point>>());
    ne.setKSearch(o.knn);
    ne.setViewPoint(camera.x(), camera.y(), camera.z());
    ne.compute(normals);
  }
  auto pcd = std::make_shared<open3d::geometry::PointCloud>();
  pcd->points_.reserve(pc->size());
  pcd->normals_.reserve(pc->size());
  for (std::size_t i = 0; i < pc->size(); ++i) {
    const Eigen::Vector3f nv = normals[i].getNormalVector3fMap();
    if (!nv.allFinite()) continue;  // PCL's mark for too few neighbours
    pcd->points_.emplace_back((*pc)[i].getVector3fMap().cast<double>());
    pcd->normals_.emplace_back(nv.cast<double>());
  }
  stages["normals_s"] = since(t0);
  points["with_normals"] = pcd->points_.size();

  // 4. Screened Poisson (Open3D: PCL's Poisson returns no densities to prune by).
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
  // What the clean-up removes, for the report: each removed non-manifold vertex leaves a hole.
  nlohmann::json removed;
  const std::size_t triangles = poisson->triangles_.size();
  poisson->RemoveNonManifoldEdges();
  removed["nonmanifold_edge_triangles"] = triangles - poisson->triangles_.size();
  std::size_t nonmanifold_vertices = 0;
  for (int pass = 0; pass < 5; ++pass) {
    const auto bad = poisson->GetNonManifoldVertices();
    if (bad.empty()) break;
    nonmanifold_vertices += bad.size();
    std::vector<bool> mask(poisson->vertices_.size(), false);
    for (int v : bad) mask[static_cast<std::size_t>(v)] = true;
    poisson->RemoveVerticesByMask(mask);
    poisson->RemoveNonManifoldEdges();
  }
  removed["nonmanifold_vertices"] = nonmanifold_vertices;
  {
    auto [cluster, count, area] = poisson->ClusterConnectedTriangles();
    (void)area;
    if (!count.empty()) {
      const int largest = static_cast<int>(std::max_element(count.begin(), count.end()) - count.begin());
      std::vector<bool> drop(cluster.size());
      for (std::size_t i = 0; i < cluster.size(); ++i) drop[i] = cluster[i] != largest;
      removed["small_component_triangles"] = std::count(drop.begin(), drop.end(), true);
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
  r["points"] = points;
  r["poisson_vertices"] = n_poisson;
  r["camera_m"] = {camera.x(), camera.y(), camera.z()};
  r["options"] = {{"voxel_m", o.voxel_m}, {"knn", o.knn}, {"depth", o.depth}, {"density_quantile", o.density_quantile},
                  {"cluster_eps_m", o.cluster_eps_m}, {"cluster_min_points", o.cluster_min_points},
                  {"auto_crop", o.auto_crop && !(o.crop_min && o.crop_max)}};
  r["stages"] = stages;
  r["cleanup_removed"] = removed;
  r["seconds"] = since(t_all);
  return result;
}

}  // namespace robus::mesh
