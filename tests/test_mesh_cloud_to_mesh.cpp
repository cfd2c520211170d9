// cloud2mesh on the digital phantom's stereo cloud: distance of the mesh to the true skin,
// topology, and the surface queries (closest point, barycentric interpolation).
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "core/errors.h"
#include "mesh/cloud_to_mesh.h"
#include "mesh/surface_query.h"
#include "sim/phantom.h"
#include "sim/stereo_camera.h"

using namespace robus;

namespace {

struct Meshed {
  io::TriangleMesh mesh;
  nlohmann::json report;
};

const Meshed& phantom_mesh() {
  static const Meshed m = [] {
    sim::Phantom ph;
    sim::StereoCameraOptions co;
    const io::PointCloud cloud = sim::render_cloud(ph, co);
    auto r = mesh::cloud_to_mesh(cloud, {}, "phantom.pcd");
    return Meshed{r.mesh, r.report};
  }();
  return m;
}

}  // namespace

TEST(CloudToMesh, MeshIsWithinAMillimetreOfTheTrueSkin) {
  const auto& m = phantom_mesh();
  sim::Phantom ph;
  const sim::SkinMesh skin = ph.skin_mesh(360, 420);
  const mesh::MeshSurface truth(skin.vertices, skin.triangles, skin.normals);
  std::vector<double> d;
  for (const auto& v : m.mesh.vertices) {
    // Supported region: the top skin, away from the cut end faces and the table junction.
    if (std::abs(v.z()) > ph.options().half_length - 0.005 || v.y() < 0.01) continue;
    d.push_back(truth.closest_point(v).distance);
  }
  ASSERT_GT(d.size(), 10000u);
  std::sort(d.begin(), d.end());
  double mean = 0.0;
  for (double x : d) mean += x;
  mean /= d.size();
  const double p95 = d[static_cast<std::size_t>(0.95 * (d.size() - 1))];
  std::printf("cloud2mesh vs true skin over %zu vertices: mean %.3f mm, p95 %.3f mm, max %.3f mm\n", d.size(),
              mean * 1e3, p95 * 1e3, d.back() * 1e3);
  EXPECT_LE(mean, 0.0010);
  EXPECT_LE(p95, 0.0030);
}

TEST(CloudToMesh, TopologyIsManifoldWithBoundaryAndReportedTruthfully) {
  const auto& m = phantom_mesh();
  const auto topo = mesh::mesh_topology(m.mesh);
  EXPECT_EQ(topo.components, 1);
  EXPECT_TRUE(topo.edge_manifold);
  EXPECT_TRUE(topo.vertex_manifold);
  EXPECT_FALSE(topo.watertight);
  EXPECT_GE(topo.boundary_loops, 1);
  EXPECT_EQ(m.report["watertight"], false);
  EXPECT_EQ(m.report["boundary_loops"], topo.boundary_loops);
  EXPECT_EQ(m.report["vertices"], m.mesh.vertices.size());
  for (const char* k : {"downsample_s", "crop_s", "normals_s", "poisson_s", "prune_s", "cleanup_s"})
    EXPECT_TRUE(m.report["stages"].contains(k)) << k;
  // Normals face the camera (up, out of the phantom) on top.
  int up = 0, top = 0;
  for (std::size_t i = 0; i < m.mesh.vertices.size(); ++i)
    if (m.mesh.vertices[i].y() > 0.14) {
      ++top;
      up += m.mesh.normals[i].y() > 0.5;
    }
  EXPECT_GT(up, 0.99 * top);
}

TEST(CloudToMesh, RefusesCloudsItCannotMesh) {
  io::PointCloud tiny;
  tiny.has_viewpoint = true;
  for (int i = 0; i < 50; ++i) tiny.points.emplace_back(0.001f * i, 0.0f, 0.0f);
  EXPECT_THROW(mesh::cloud_to_mesh(tiny, {}, "tiny.pcd"), InputError);
  io::PointCloud noview = tiny;
  noview.has_viewpoint = false;
  EXPECT_THROW(mesh::cloud_to_mesh(noview, {}, "noview.pcd"), InputError);
}

TEST(SurfaceQuery, ClosestPointMatchesBruteForceAndInterpolates) {
  sim::Phantom ph;
  const sim::SkinMesh skin = ph.skin_mesh(60, 70);
  const mesh::MeshSurface s(skin.vertices, skin.triangles, skin.normals);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> ux(-0.16, 0.16), uy(-0.02, 0.25), uz(-0.2, 0.2);
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3d q(ux(rng), uy(rng), uz(rng));
    const auto c = s.closest_point(q);
    double best = 1e9;
    for (const auto& t : skin.triangles) {
      Eigen::Vector3d b;
      best = std::min(best, (mesh::closest_point_on_triangle(q, skin.vertices[t[0]], skin.vertices[t[1]],
                                                              skin.vertices[t[2]], &b) - q).norm());
    }
    EXPECT_NEAR(c.distance, best, 1e-12);
    EXPECT_NEAR((s.position(c.face, c.barycentric) - c.position).norm(), 0.0, 1e-12);
    EXPECT_NEAR(c.barycentric.sum(), 1.0, 1e-12);
    EXPECT_NEAR(s.normal(c.face, c.barycentric).norm(), 1.0, 1e-12);
  }
  // At a vertex the interpolated normal is the vertex normal.
  const auto& t = skin.triangles[100];
  EXPECT_NEAR((s.normal(100, {1, 0, 0}) - skin.normals[t[0]]).norm(), 0.0, 1e-12);
}
