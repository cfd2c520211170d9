#pragma once
// From a stereo point cloud to a surface mesh of the phantom (the paper's "Vision for
// Patient-Specific Ultrasound Path Planning"): crop, voxel downsample, k-nearest-neighbour
// normals oriented toward the camera, screened Poisson reconstruction (Open3D, which returns a
// density per vertex), pruning of low-density (extrapolated) vertices, clean-up to a manifold
// mesh, largest connected component.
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
  double voxel_m = 0.002;           // voxel downsampling (0 = none)
  int knn = 30;                     // neighbours for normals
  std::optional<Eigen::Vector3d> camera;  // default: the cloud's recorded viewpoint
  int depth = 9;                    // Poisson octree depth
  double density_quantile = 0.06;   // vertices below this density quantile are pruned
  // Open3D threads of the Poisson solve: one gives the same mesh on every run (with more they
  // differ run to run, and on 2 cores they are no faster: ../shared/NOTES.md).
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
