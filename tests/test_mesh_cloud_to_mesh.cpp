// cloud2mesh on the digital phantom's stereo cloud: distance of the mesh to the true skin,
// topology, and the surface queries (closest point, barycentric interpolation).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <random>
#include <set>
#include <tuple>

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

// A table (y = 0) seen from above, a spherical dome standing on it (radius 0.1 m, centre 0.04 m
// below the table, so 0.06 m high), about 1 mm apart (0.3 mm of jitter across, 0.2 mm of depth
// noise: a stereo cloud is no lattice); the table is hidden under
// the dome. Plus a trail of 16 stereo-speckle points 6 mm apart leaving the dome's side at 20 mm
// height, and a far point: the scene the automatic crop must cut to the dome.
constexpr double kDomeRadius = 0.1, kDomeCentreY = -0.04;
io::PointCloud table_and_dome() {
  io::PointCloud c;
  c.has_viewpoint = true;
  c.viewpoint_position = {0.0, 0.6, 0.05};
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.0002f);
  std::uniform_real_distribution<double> jitter(-0.0003, 0.0003);
  const double foot = std::sqrt(kDomeRadius * kDomeRadius - kDomeCentreY * kDomeCentreY);
  for (int i = -200; i <= 200; ++i)
    for (int k = -200; k <= 200; ++k) {
      const double x = 0.001 * i + jitter(rng), z = 0.001 * k + jitter(rng), r2 = x * x + z * z;
      const double y = r2 < foot * foot ? kDomeCentreY + std::sqrt(kDomeRadius * kDomeRadius - r2) : 0.0;
      c.points.emplace_back(x, y + noise(rng), z);
    }
  for (int j = 0; j < 16; ++j) c.points.emplace_back(0.084 + 0.006 * j, 0.02, 0.0);
  c.points.emplace_back(40.0, 3.0, -30.0);
  return c;
}

double dome_distance(const Eigen::Vector3d& v) { return std::abs((v - Eigen::Vector3d(0, kDomeCentreY, 0)).norm() - kDomeRadius); }

}  // namespace

TEST(CloudToMesh, TableIsCutAwayAndTheDomeMeshedToASubmillimetre) {
  const io::PointCloud cloud = table_and_dome();
  mesh::CloudToMeshOptions o;
  o.depth = 8;
  const auto r = mesh::cloud_to_mesh(cloud, o, "dome.pcd");
  const auto& pts = r.report["points"];
  // Jittered 1 mm samples on a 2 mm grid: about 0.43 survive (with the far point: PCL's grid alone
  // refuses a 40 m box and keeps every point).
  EXPECT_LT(pts["downsampled"].get<double>(), 0.5 * pts["input"].get<double>());
  EXPECT_GT(pts["downsampled"].get<double>(), 0.35 * pts["input"].get<double>());
  // The dome above the 4 mm band over the table: its area (2 pi R h, h = 0.056 m) in 2 mm leaves,
  // more where the slope crosses leaves; the table's 33 000 leaves around it are gone.
  const double dome_leaves = 2 * M_PI * kDomeRadius * 0.056 / (0.002 * 0.002);
  EXPECT_LT(pts["cropped"].get<double>(), 1.3 * dome_leaves);
  EXPECT_GT(pts["cropped"].get<double>(), 0.95 * dome_leaves);
  const auto& plane = r.report["stages"]["table_plane"];
  EXPECT_NEAR(plane[1].get<double>(), 1.0, 1e-4);  // the table's normal, toward the camera
  EXPECT_NEAR(plane[3].get<double>(), 0.0, 2e-4);
  // No mesh on the table (Poisson extrapolates the dome a little below the 4 mm cut, not to the
  // table), none on the speckle trail; the dome within a fraction of a millimetre.
  std::vector<double> d;
  double max_all = 0.0;
  for (const auto& v : r.mesh.vertices) {
    EXPECT_GT(v.y(), 0.0007);
    max_all = std::max(max_all, dome_distance(v));
    if (v.y() > 0.01) d.push_back(dome_distance(v));
  }
  ASSERT_GT(d.size(), 5000u);
  std::sort(d.begin(), d.end());
  double mean = 0.0;
  for (double x : d) mean += x;
  mean /= d.size();
  const double p95 = d[static_cast<std::size_t>(0.95 * (d.size() - 1))];
  std::printf("dome: %zu points cropped, mesh %zu vertices; mean %.3f mm, p95 %.3f mm, max (all) %.3f mm\n",
              pts["cropped"].get<std::size_t>(), r.mesh.vertices.size(), mean * 1e3, p95 * 1e3, max_all * 1e3);
  EXPECT_LT(mean, 0.00025);
  EXPECT_LT(p95, 0.0007);
  EXPECT_LT(max_all, 0.004);
  EXPECT_EQ(r.report["components"], 1);
  EXPECT_EQ(r.report["boundary_loops"], 1);
  // The same cloud gives the same mesh.
  const auto again = mesh::cloud_to_mesh(cloud, o, "dome.pcd");
  EXPECT_EQ(again.mesh.vertices, r.mesh.vertices);
  EXPECT_EQ(again.mesh.normals, r.mesh.normals);
  EXPECT_EQ(again.mesh.triangles, r.mesh.triangles);
}

// The voxel grid against its definition: the leaves counted independently, the centroids of a
// leaf's points; moving the cloud moves the result (the leaves are the cloud's, not the frame's).
TEST(CloudToMesh, VoxelDownsampleIsTheLeafCentroidsAnchoredAtTheCloud) {
  // The cloud's minimum corner is a point of it, so the leaves are known: they start half a leaf
  // below it. Points closer than 0.4 um to a leaf face are left out (float and double would put
  // them in different leaves).
  const double leaf = 0.004;
  const Eigen::Vector3d lo(-0.05, -0.01, 0.25), origin = lo - Eigen::Vector3d::Constant(leaf / 2);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3f> pts{lo.cast<float>()};
  using Key = std::tuple<long, long, long>;
  auto key_of = [&](const Eigen::Vector3d& p) {
    const Eigen::Vector3d q = (p - origin) / leaf;
    return Key{std::lround(std::floor(q.x())), std::lround(std::floor(q.y())), std::lround(std::floor(q.z()))};
  };
  while (pts.size() < 20000) {
    const Eigen::Vector3f p = (lo + Eigen::Vector3d(0.1 * u(rng), 0.02 * u(rng), 0.1 * u(rng))).cast<float>();
    const Eigen::Array3d f = ((p.cast<double>() - origin) / leaf).array();
    const Eigen::Array3d frac = f - f.floor();
    if ((frac.min(1.0 - frac) < 1e-4).any()) continue;
    pts.push_back(p);
  }
  std::map<Key, std::pair<Eigen::Vector3d, int>> leaves;
  for (const auto& p : pts) {
    auto& l = leaves.try_emplace(key_of(p.cast<double>()), Eigen::Vector3d::Zero(), 0).first->second;
    l.first += p.cast<double>();
    ++l.second;
  }
  const auto out = mesh::voxel_downsample(pts, leaf);
  EXPECT_EQ(out.size(), leaves.size());
  std::set<Key> hit;
  for (const auto& c : out) {
    const Key key = key_of(c.cast<double>());
    auto it = leaves.find(key);
    ASSERT_NE(it, leaves.end()) << c.transpose();
    EXPECT_LT((c.cast<double>() - it->second.first / it->second.second).norm(), 1e-6);
    hit.insert(key);
  }
  EXPECT_EQ(hit.size(), leaves.size());
  // Moved by a fraction of a leaf: the same leaves, moved.
  const Eigen::Vector3f shift(0.0013f, -0.0027f, 0.0009f);
  std::vector<Eigen::Vector3f> moved;
  for (const auto& p : pts) moved.push_back(p + shift);
  const auto out2 = mesh::voxel_downsample(moved, leaf);
  ASSERT_EQ(out2.size(), out.size());
  double worst = 0.0;
  for (std::size_t i = 0; i < out.size(); ++i) worst = std::max(worst, double((out2[i] - shift - out[i]).norm()));
  EXPECT_LT(worst, 1e-6);
  // Far points beyond the corner's other side (a 60 x 5 x 70 m box of 2 mm leaves, a thousand
  // times PCL's 2^31) each keep a leaf of their own, the others are as without them.
  std::vector<Eigen::Vector3f> far = pts;
  far.emplace_back(60.0f, 5.0f, 40.0f);
  far.emplace_back(45.0f, 2.0f, 70.0f);
  EXPECT_EQ(mesh::voxel_downsample(far, 0.002).size(), mesh::voxel_downsample(pts, 0.002).size() + 2);
}

// The largest cluster against DBSCAN's definition, brute force: a dense patch, a trail of sparse
// points chained to it (PCL's Euclidean clustering alone takes them), a denser but smaller patch.
TEST(CloudToMesh, LargestClusterIsDbscans) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = 0; i < 40; ++i)
    for (int k = 0; k < 40; ++k) pts.emplace_back(0.002f * i, 0.0f, 0.002f * k);  // 78 x 78 mm, 2 mm apart
  for (int j = 1; j <= 20; ++j) pts.emplace_back(0.078f + 0.006f * j, 0.0f, 0.04f);  // the trail
  for (int i = 0; i < 10; ++i)
    for (int k = 0; k < 10; ++k) pts.emplace_back(0.5f + 0.001f * i, 0.0f, 0.001f * k);
  const double eps = 0.008;
  const int min_points = 10;
  const auto body = mesh::largest_dbscan_cluster(pts, eps, min_points);
  ASSERT_EQ(body.size(), pts.size());
  // DBSCAN: core points, the clusters of core points within eps, the border points of the largest.
  const std::size_t n = pts.size();
  std::vector<bool> core(n);
  for (std::size_t i = 0; i < n; ++i) {
    int c = 0;
    for (std::size_t j = 0; j < n; ++j) c += (pts[i] - pts[j]).norm() <= eps;
    core[i] = c >= min_points;
  }
  std::vector<int> label(n, -1);
  int labels = 0;
  for (std::size_t s = 0; s < n; ++s) {
    if (!core[s] || label[s] >= 0) continue;
    std::vector<std::size_t> stack{s};
    label[s] = labels;
    while (!stack.empty()) {
      const auto i = stack.back();
      stack.pop_back();
      for (std::size_t j = 0; j < n; ++j)
        if (core[j] && label[j] < 0 && (pts[i] - pts[j]).norm() <= eps) {
          label[j] = labels;
          stack.push_back(j);
        }
    }
    ++labels;
  }
  ASSERT_EQ(labels, 2);
  std::size_t expected = 0, trail = 0;
  for (std::size_t i = 0; i < n; ++i) {
    bool in = label[i] == 0;
    for (std::size_t j = 0; j < n && !in && !core[i]; ++j) in = label[j] == 0 && (pts[i] - pts[j]).norm() <= eps;
    EXPECT_EQ(body[i], in) << i;
    expected += in;
    trail += in && i >= 1600 && i < 1620;
  }
  EXPECT_EQ(expected, 1600u + 1u);  // the patch and the trail's first point, 6 mm from its edge
  EXPECT_EQ(trail, 1u);
}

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
