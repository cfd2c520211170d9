#pragma once
// From a stereo point cloud to a surface mesh of the phantom (the paper's "Vision for
// Patient-Specific Ultrasound Path Planning"). The cloud stages are PCL's: voxel grid, then a crop
// box or the automatic crop (RANSAC table plane, the points on the camera's side of it, the
// largest DBSCAN-style cluster: radius outlier removal for the core points, Euclidean clusters of
// them, the border points), k-nearest-neighbour normals flipped toward the camera. The surface
// stages are Open3D's: screened Poisson reconstruction (PCL's returns no per-vertex density),
// pruning of low-density (extrapolated) vertices, clean-up to a manifold mesh, largest connected
// component. The same cloud and options give the same mesh, byte for byte, on any load.
#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/mesh_io.h"
#include "io/point_cloud.h"

namespace robus::mesh {

struct CloudToMeshOptions {
  // Crop box (m, the cloud's frame). Without one, `auto_crop` removes the dominant plane
  // (the table) and everything on the far side of it, and keeps the largest cluster.
  std::optional<Eigen::Vector3d> crop_min, crop_max;
  bool auto_crop = true;
  double plane_distance_m = 0.004;  // RANSAC inlier distance for the table plane
  double cluster_eps_m = 0.008;     // DBSCAN neighbourhood for the body cluster
  int cluster_min_points = 10;      // ... and the points (itself included) a core point has in it
  double voxel_m = 0.002;           // voxel downsampling (0 = none)
  int knn = 30;                     // neighbours for normals
  std::optional<Eigen::Vector3d> camera;  // default: the cloud's recorded viewpoint
  int depth = 9;                    // Poisson octree depth
  double density_quantile = 0.06;   // vertices below this density quantile are pruned
  // OpenMP threads of every stage (Open3D's Poisson solve and clean-up, PCL's): one gives the same
  // mesh on every run (with more the Poisson mesh differs run to run, and on 2 cores it is no
  // faster: ../shared/NOTES.md), and no thread team spins waiting for a core another process holds.
  int threads = 1;
  std::uint64_t seed = 1;           // RANSAC
};

struct CloudToMeshResult {
  io::TriangleMesh mesh;            // with vertex normals
  nlohmann::json report;            // vertices, triangles, topology, stage times
};

// Throws InputError(path, ...) for clouds it cannot mesh (too few points after cropping, no
// viewpoint and no --camera, ...).
CloudToMeshResult cloud_to_mesh(const io::PointCloud& cloud, const CloudToMeshOptions& options,
                                const std::string& path_for_messages);

// The two PCL cloud stages that are more than a call, on plain points (the tests compare them with
// their definitions). The voxel grid's leaves are anchored at the cloud's bounding-box minimum
// less half a leaf; each occupied leaf gives its points' centroid. The cluster is DBSCAN's (core
// points: at least `min_points` points, themselves included, within `eps`): the largest one, with
// its border points; empty when no point is a core point.
std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& points, double leaf_m);
std::vector<bool> largest_dbscan_cluster(const std::vector<Eigen::Vector3f>& points, double eps_m, int min_points);

// Topology of a triangle mesh: connected components, boundary loops, manifoldness.
struct MeshTopology {
  int components = 0;
  int boundary_loops = 0;
  bool edge_manifold = false;
  bool vertex_manifold = false;
  bool watertight = false;
};
MeshTopology mesh_topology(const io::TriangleMesh& mesh);

}  // namespace robus::mesh
