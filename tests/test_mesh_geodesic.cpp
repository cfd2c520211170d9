// FlipOut geodesics (lib/mesh/geodesic.h): flat meshes against straight segments, curved meshes
// against CGAL's exact Surface_mesh_shortest_path, boundary paths, a shared 20-leg network and
// invalid input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "mesh/geodesic.h"

#if __has_include(<CGAL/Surface_mesh_shortest_path.h>)
#define ROBUS_TEST_HAVE_CGAL 1
// Header-only CGAL; without this CGAL would pick GMP/MPFR number types, which need -lgmp -lmpfr
// (tests/CMakeLists.txt links neither). Boost.Multiprecision is used instead; the predicates
// stay exact either way.
#ifndef ROBUS_TEST_CGAL_WITH_GMP
#define CGAL_DISABLE_GMP 1
#endif
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_shortest_path.h>
#endif

namespace rm = robus::mesh;

namespace {

constexpr double kPi = 3.14159265358979323846;

// nx x ny grid over the parameter rectangle [0,1]^2 mapped by `map`; each quad is split along a
// random diagonal (seeded). `keep(i, j)` can drop quads (for non-convex domains).
rm::SurfaceMesh param_grid(int nx, int ny,
                           const std::function<Eigen::Vector3d(double, double)>& map,
                           unsigned seed,
                           const std::function<bool(int, int)>& keep = nullptr) {
  rm::SurfaceMesh m;
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      m.vertices.push_back(map(double(i) / (nx - 1), double(j) / (ny - 1)));
    }
  }
  std::mt19937 rng(seed);
  std::bernoulli_distribution coin(0.5);
  for (int j = 0; j + 1 < ny; ++j) {
    for (int i = 0; i + 1 < nx; ++i) {
      const bool diag = coin(rng);
      if (keep && !keep(i, j)) continue;
      const int a = j * nx + i, b = a + 1, c = a + nx + 1, d = a + nx;
      if (diag) {
        m.triangles.emplace_back(a, b, c);
        m.triangles.emplace_back(a, c, d);
      } else {
        m.triangles.emplace_back(a, b, d);
        m.triangles.emplace_back(b, c, d);
      }
    }
  }
  return m;
}

int vid(int i, int j, int nx) { return j * nx + i; }

double polyline_length(const rm::GeodesicPath& p) {
  double l = 0.0;
  for (size_t i = 1; i < p.points.size(); ++i) l += (p.points[i] - p.points[i - 1]).norm();
  return l;
}

// Distance of x to triangle f and whether it is inside (barycentric >= -tol).
bool in_face(const rm::SurfaceMesh& m, int f, const Eigen::Vector3d& x, double tol) {
  const Eigen::Vector3d a = m.vertices[m.triangles[f][0]];
  const Eigen::Vector3d b = m.vertices[m.triangles[f][1]];
  const Eigen::Vector3d c = m.vertices[m.triangles[f][2]];
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double area2 = n.norm();
  const Eigen::Vector3d un = n / area2;
  if (std::abs(un.dot(x - a)) > tol) return false;
  const double scale = std::max({(b - a).norm(), (c - b).norm(), (a - c).norm()});
  const double wa = (c - b).cross(x - b).dot(un) / area2;
  const double wb = (a - c).cross(x - c).dot(un) / area2;
  const double wc = (b - a).cross(x - a).dot(un) / area2;
  const double btol = tol / scale * 4.0;
  return wa >= -btol && wb >= -btol && wc >= -btol;
}

// Structural checks every result must pass: ends, surface points, points in their faces,
// polyline length == intrinsic length, shorter than the edge path.
void check_path(const rm::SurfaceMesh& m, const rm::GeodesicPath& p, int from, int to) {
  ASSERT_GE(p.points.size(), 1u);
  ASSERT_EQ(p.points.size(), p.surface_points.size());
  ASSERT_EQ(p.segment_faces.size() + 1, p.points.size());
  EXPECT_EQ((p.points.front() - m.vertices[from]).norm(), 0.0);
  EXPECT_EQ((p.points.back() - m.vertices[to]).norm(), 0.0);
  EXPECT_EQ(p.path_vertices.front(), from);
  EXPECT_EQ(p.path_vertices.back(), to);
  for (size_t i = 0; i < p.points.size(); ++i) {
    const rm::SurfacePoint& s = p.surface_points[i];
    const Eigen::Vector3d q = (1.0 - s.t) * m.vertices[s.v0] + s.t * m.vertices[s.v1];
    EXPECT_LT((q - p.points[i]).norm(), 1e-12) << "surface point " << i;
    if (s.type == rm::SurfacePoint::Type::Edge) {
      EXPECT_GE(s.t, 0.0);
      EXPECT_LE(s.t, 1.0);
    }
  }
  for (size_t i = 0; i + 1 < p.points.size(); ++i) {
    const int f = p.segment_faces[i];
    ASSERT_GE(f, 0);
    ASSERT_LT(f, static_cast<int>(m.triangles.size()));
    EXPECT_TRUE(in_face(m, f, p.points[i], 1e-9)) << "point " << i << " not in face " << f;
    EXPECT_TRUE(in_face(m, f, p.points[i + 1], 1e-9)) << "point " << i + 1 << " not in face " << f;
  }
  EXPECT_NEAR(polyline_length(p), p.length_m, 1e-9 * std::max(1.0, p.length_m));
  EXPECT_LE(p.length_m, p.dijkstra_length_m * (1.0 + 1e-12));
}

std::vector<std::pair<int, int>> random_pairs(int nv, int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> pick(0, nv - 1);
  std::vector<std::pair<int, int>> out;
  while (static_cast<int>(out.size()) < count) {
    const int a = pick(rng), b = pick(rng);
    if (a != b) out.emplace_back(a, b);
  }
  return out;
}

#ifdef ROBUS_TEST_HAVE_CGAL
using CgalKernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using CgalMesh = CGAL::Surface_mesh<CgalKernel::Point_3>;
using CgalTraits = CGAL::Surface_mesh_shortest_path_traits<CgalKernel, CgalMesh>;
using CgalSP = CGAL::Surface_mesh_shortest_path<CgalTraits>;

CgalMesh to_cgal(const rm::SurfaceMesh& m) {
  CgalMesh cm;
  std::vector<CgalMesh::Vertex_index> vs;
  for (const auto& v : m.vertices) vs.push_back(cm.add_vertex(CgalKernel::Point_3(v.x(), v.y(), v.z())));
  for (const auto& t : m.triangles) cm.add_face(vs[t[0]], vs[t[1]], vs[t[2]]);
  return cm;
}

// Exact geodesic distances from `from` to every vertex.
std::vector<double> cgal_distances(const CgalMesh& cm, int from) {
  CgalSP sp(cm);
  sp.add_source_point(*std::next(cm.vertices().begin(), from));
  sp.build_sequence_tree();
  std::vector<double> d;
  for (auto v : cm.vertices()) d.push_back(sp.shortest_distance_to_source_points(v).first);
  return d;
}

// FlipOut vs CGAL for `pairs`: returns the max relative error; also checks each path.
double compare_with_cgal(const rm::SurfaceMesh& m, const std::vector<std::pair<int, int>>& pairs,
                         double* max_dijkstra_ratio = nullptr) {
  const CgalMesh cm = to_cgal(m);
  double worst = 0.0, ratio = 0.0;
  int shorter = 0;
  for (const auto& [a, b] : pairs) {
    const rm::GeodesicPath p = rm::geodesic(m, a, b);
    check_path(m, p, a, b);
    EXPECT_TRUE(p.converged);
    const double exact = cgal_distances(cm, a)[b];
    const double rel = std::abs(p.length_m - exact) / exact;
    worst = std::max(worst, rel);
    ratio = std::max(ratio, p.dijkstra_length_m / p.length_m);
    EXPECT_LT(rel, 1e-3) << "pair " << a << " -> " << b << ": flipout " << p.length_m
                         << " cgal " << exact << " dijkstra " << p.dijkstra_length_m;
    EXPECT_GE(p.dijkstra_length_m, p.length_m);
    if (p.dijkstra_length_m > p.length_m * (1.0 + 1e-9)) ++shorter;
  }
  // Random pairs are rarely joined by a single geodesic edge path; most must get shorter.
  EXPECT_GE(shorter, static_cast<int>(pairs.size()) - 2);
  if (max_dijkstra_ratio) *max_dijkstra_ratio = ratio;
  return worst;
}
#endif

}  // namespace

TEST(GeodesicFlat, RandomDiagonalGridIsStraight) {
  const int nx = 31, ny = 25;
  const rm::SurfaceMesh m = param_grid(
      nx, ny, [](double u, double v) { return Eigen::Vector3d(u, 0.8 * v, 0.0); }, 7);
  for (const auto& [a, b] : random_pairs(static_cast<int>(m.vertices.size()), 25, 11)) {
    const rm::GeodesicPath p = rm::geodesic(m, a, b);
    check_path(m, p, a, b);
    const Eigen::Vector3d pa = m.vertices[a], pb = m.vertices[b];
    const double straight = (pb - pa).norm();
    EXPECT_TRUE(p.converged);
    EXPECT_NEAR(p.length_m, straight, 1e-9 * straight) << a << " -> " << b;
    EXPECT_GE(p.dijkstra_length_m, straight * (1.0 - 1e-12));
    const Eigen::Vector3d dir = (pb - pa) / straight;
    for (const auto& q : p.points) {
      const Eigen::Vector3d r = q - pa;
      EXPECT_LT((r - r.dot(dir) * dir).norm(), 1e-9 * straight);
    }
  }
}

TEST(GeodesicFlat, JitteredGridIsStraightAndShorterThanDijkstra) {
  const int nx = 30, ny = 30;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> jit(-0.3, 0.3);
  const double h = 1.0 / (nx - 1);
  std::vector<Eigen::Vector2d> offs(nx * ny);
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      // Keep the boundary straight so the domain stays convex.
      const double ox = (i == 0 || i == nx - 1) ? 0.0 : jit(rng) * h;
      const double oy = (j == 0 || j == ny - 1) ? 0.0 : jit(rng) * h;
      offs[vid(i, j, nx)] = Eigen::Vector2d(ox, oy);
    }
  }
  const rm::SurfaceMesh m = param_grid(
      nx, ny,
      [&](double u, double v) {
        const int i = static_cast<int>(std::lround(u * (nx - 1)));
        const int j = static_cast<int>(std::lround(v * (ny - 1)));
        const Eigen::Vector2d o = offs[vid(i, j, nx)];
        // Tilted plane in 3D: still flat.
        const double s = u + o.x(), t = v + o.y();
        return Eigen::Vector3d(0.1 + 0.8 * s, 0.2 + t, 0.3 + 0.6 * s);
      },
      5);
  for (const auto& [a, b] : random_pairs(static_cast<int>(m.vertices.size()), 25, 13)) {
    const rm::GeodesicPath p = rm::geodesic(m, a, b);
    check_path(m, p, a, b);
    const double straight = (m.vertices[b] - m.vertices[a]).norm();
    EXPECT_TRUE(p.converged);
    EXPECT_NEAR(p.length_m, straight, 1e-9 * straight);
    EXPECT_GT(p.dijkstra_length_m, straight * (1.0 + 1e-6));
    const Eigen::Vector3d dir = (m.vertices[b] - m.vertices[a]) / straight;
    for (const auto& q : p.points) {
      const Eigen::Vector3d r = q - m.vertices[a];
      EXPECT_LT((r - r.dot(dir) * dir).norm(), 1e-9 * straight);
    }
  }
}

TEST(GeodesicBoundary, LShapeWrapsAroundReentrantCorner) {
  // [0,2]^2 minus (1,2]x(1,2], spacing 0.1; the path must pass through the corner (1,1).
  const int n = 21;
  const rm::SurfaceMesh m = param_grid(
      n, n, [](double u, double v) { return Eigen::Vector3d(2 * u, 2 * v, 0.0); }, 17,
      [](int i, int j) { return !(i >= 10 && j >= 10); });
  const int a = vid(19, 9, n), b = vid(9, 19, n), corner = vid(10, 10, n);
  const rm::GeodesicPath p = rm::geodesic(m, a, b);
  check_path(m, p, a, b);
  EXPECT_TRUE(p.converged);
  const double expected = (m.vertices[corner] - m.vertices[a]).norm() +
                          (m.vertices[b] - m.vertices[corner]).norm();
  EXPECT_NEAR(p.length_m, expected, 1e-9 * expected);
  EXPECT_NE(std::find(p.path_vertices.begin(), p.path_vertices.end(), corner),
            p.path_vertices.end());
}

TEST(GeodesicBoundary, PathAlongStraightBoundaryStaysOnIt) {
  const int n = 15;
  const rm::SurfaceMesh m = param_grid(
      n, n, [](double u, double v) { return Eigen::Vector3d(u, v, 0.0); }, 21);
  // Bottom edge, left edge, and from a corner along the boundary to the far corner.
  for (const auto& [a, b] : std::vector<std::pair<int, int>>{
           {vid(0, 0, n), vid(n - 1, 0, n)}, {vid(0, 2, n), vid(0, n - 3, n)},
           {vid(n - 1, 0, n), vid(n - 1, n - 1, n)}}) {
    const rm::GeodesicPath p = rm::geodesic(m, a, b);
    check_path(m, p, a, b);
    EXPECT_TRUE(p.converged);
    const double straight = (m.vertices[b] - m.vertices[a]).norm();
    EXPECT_NEAR(p.length_m, straight, 1e-12);
    EXPECT_NEAR(p.dijkstra_length_m, straight, 1e-12);
    EXPECT_EQ(p.flips, 0);
  }
}

TEST(GeodesicBoundary, CylinderBoundaryArcIsGeodesic) {
  // Half cylinder radius 0.1: its triangulation develops isometrically onto a flat rectangle, so
  // the path between the two ends of the circular boundary runs along that boundary (a curved
  // boundary in 3D, straight in the development).
  const int nu = 24, nv = 12;
  const double R = 0.1;
  const rm::SurfaceMesh m = param_grid(
      nu, nv,
      [&](double u, double v) {
        const double th = kPi * u;
        return Eigen::Vector3d(R * std::cos(th), 0.3 * v, R * std::sin(th));
      },
      23);
  const int a = vid(0, 0, nu), b = vid(nu - 1, 0, nu);
  const rm::GeodesicPath p = rm::geodesic(m, a, b);
  check_path(m, p, a, b);
  EXPECT_TRUE(p.converged);
  // On the developed cylinder the boundary arc is a straight segment of length pi R (chords).
  double arc = 0.0;
  for (int i = 0; i + 1 < nu; ++i) arc += (m.vertices[vid(i + 1, 0, nu)] - m.vertices[vid(i, 0, nu)]).norm();
  EXPECT_NEAR(p.length_m, arc, 1e-9);
}

#ifdef ROBUS_TEST_HAVE_CGAL
TEST(GeodesicCgal, SphereCap) {
  const double R = 0.2;
  const rm::SurfaceMesh m = param_grid(
      21, 21,
      [&](double u, double v) {
        const double x = 0.2 * (u - 0.5), y = 0.2 * (v - 0.5);
        return Eigen::Vector3d(x, y, std::sqrt(R * R - x * x - y * y));
      },
      31);
  double ratio = 0.0;
  const double err = compare_with_cgal(m, random_pairs(static_cast<int>(m.vertices.size()), 8, 41), &ratio);
  std::printf("[sphere cap] max rel error vs CGAL %.3g, max dijkstra/flipout %.4f\n", err, ratio);
}

TEST(GeodesicCgal, Cylinder) {
  // Quarter cylinder: the shortest paths do not wrap, so local = global.
  const double R = 0.1;
  const rm::SurfaceMesh m = param_grid(
      20, 20,
      [&](double u, double v) {
        const double th = 0.5 * kPi * u;
        return Eigen::Vector3d(R * std::cos(th), R * std::sin(th), 0.2 * v);
      },
      37);
  double ratio = 0.0;
  const double err = compare_with_cgal(m, random_pairs(static_cast<int>(m.vertices.size()), 8, 43), &ratio);
  std::printf("[cylinder] max rel error vs CGAL %.3g, max dijkstra/flipout %.4f\n", err, ratio);
}

TEST(GeodesicCgal, HeightField) {
  // z = 0.05 sin(x) cos(y) scaled to a 0.3 m patch with a few bumps.
  const rm::SurfaceMesh m = param_grid(
      24, 24,
      [](double u, double v) {
        const double x = 0.3 * u, y = 0.3 * v;
        return Eigen::Vector3d(x, y, 0.02 * std::sin(12.0 * x) * std::cos(10.0 * y));
      },
      47);
  double ratio = 0.0;
  const double err = compare_with_cgal(m, random_pairs(static_cast<int>(m.vertices.size()), 8, 53), &ratio);
  std::printf("[height field] max rel error vs CGAL %.3g, max dijkstra/flipout %.4f\n", err, ratio);
}

TEST(GeodesicCgal, TorusPatch) {
  // Outer part of a torus (R = 0.2, r = 0.08, positive curvature) and, above angle pi/2, a
  // strip of the inner saddle region (negative curvature).
  const double Rt = 0.2, rt = 0.08;
  const rm::SurfaceMesh m = param_grid(
      24, 18,
      [&](double u, double v) {
        const double a = 1.0 * u, b = -1.0 + 3.2 * v;
        return Eigen::Vector3d((Rt + rt * std::cos(b)) * std::cos(a),
                               (Rt + rt * std::cos(b)) * std::sin(a), rt * std::sin(b));
      },
      59);
  double ratio = 0.0;
  const double err = compare_with_cgal(m, random_pairs(static_cast<int>(m.vertices.size()), 8, 61), &ratio);
  std::printf("[torus patch] max rel error vs CGAL %.3g, max dijkstra/flipout %.4f\n", err, ratio);
}
#endif

namespace {
rm::SurfaceMesh dome(int nx, int ny) {
  return param_grid(
      nx, ny,
      [](double u, double v) {
        const double x = 0.3 * (u - 0.5), y = 0.35 * (v - 0.5);
        return Eigen::Vector3d(x, y, 0.06 * (1.0 - (x * x) / 0.04 - 0.5 * (y * y) / 0.04) +
                                         0.004 * std::sin(40.0 * x) * std::cos(30.0 * y));
      },
      71);
}

// Serpentine over a grid: lateral legs between the two side columns of each band row, plus
// the connecting legs along the side.
std::vector<std::pair<int, int>> serpentine(int nx, int ny, int legs) {
  std::vector<std::pair<int, int>> out;
  const int bands = legs / 2 + 1;
  std::vector<int> rows;
  for (int k = 0; k < bands; ++k) rows.push_back(static_cast<int>(std::lround((k + 0.5) * (ny - 1) / bands)));
  bool left_to_right = true;
  for (int k = 0; static_cast<int>(out.size()) < legs; ++k) {
    const int lo = vid(0, rows[k], nx), hi = vid(nx - 1, rows[k], nx);
    const int start = left_to_right ? lo : hi, end = left_to_right ? hi : lo;
    out.emplace_back(start, end);
    if (static_cast<int>(out.size()) == legs) break;
    const int next_row = rows[k + 1];
    out.emplace_back(end, vid(left_to_right ? nx - 1 : 0, next_row, nx));
    left_to_right = !left_to_right;
  }
  return out;
}
}  // namespace

TEST(GeodesicNetwork, TwentyLegsShareOneTriangulation) {
  const int nx = 40, ny = 46;
  const rm::SurfaceMesh m = dome(nx, ny);
  const auto legs = serpentine(nx, ny, 20);
  ASSERT_EQ(legs.size(), 20u);
  rm::GeodesicNetwork net(m);
  for (const auto& [a, b] : legs) net.add_path(a, b);
  EXPECT_EQ(net.num_paths(), 20);
  net.shorten();
  EXPECT_GT(net.total_flips(), 0);
  for (int i = 0; i < 20; ++i) {
    const rm::GeodesicPath p = net.path(i);
    check_path(m, p, legs[i].first, legs[i].second);
    EXPECT_TRUE(p.converged) << "leg " << i;
    // Same result as a geodesic on its own triangulation.
    const rm::GeodesicPath alone = rm::geodesic(m, legs[i].first, legs[i].second);
    EXPECT_NEAR(p.length_m, alone.length_m, 1e-7 * alone.length_m) << "leg " << i;
    if (i % 2 == 0) {
      EXPECT_LT(p.length_m, p.dijkstra_length_m * (1.0 - 1e-6)) << "lateral leg " << i;
    } else {
      EXPECT_LE(p.length_m, p.dijkstra_length_m) << "connecting leg " << i;
    }
  }
  // A path added after shortening runs on the flipped triangulation; older paths stay valid.
  // This one stays between the lateral legs of bands 0 and 1 (rows ~2 and ~6).
  const int ea = vid(3, 4, nx), eb = vid(nx - 4, 4, nx);
  const int extra = net.add_path(ea, eb);
  net.shorten();
  const rm::GeodesicPath pe = net.path(extra);
  check_path(m, pe, ea, eb);
  EXPECT_TRUE(pe.converged);
  const rm::GeodesicPath alone = rm::geodesic(m, ea, eb);
  EXPECT_NEAR(pe.length_m, alone.length_m, 1e-7 * alone.length_m);
  // A path crossing all legs: paths only meet at vertices, so its FlipOut wedges at the
  // crossings hold the other legs' edges; it stays a valid, shorter-than-Dijkstra path but is
  // reported as not converged.
  const int ca = vid(3, 3, nx), cb = vid(nx - 4, ny - 4, nx);
  const int crossing = net.add_path(ca, cb);
  net.shorten();
  const rm::GeodesicPath pc = net.path(crossing);
  check_path(m, pc, ca, cb);
  EXPECT_FALSE(pc.converged);
  EXPECT_GE(pc.length_m, rm::geodesic(m, ca, cb).length_m * (1.0 - 1e-9));
  for (int i = 0; i < 20; ++i) check_path(m, net.path(i), legs[i].first, legs[i].second);
}

TEST(GeodesicNetwork, OverlappingPathsStayValid) {
  // Paths crossing and sharing vertices on a flat grid: all must remain valid edge chains; the
  // ones that were not blocked are straight.
  const int n = 20;
  const rm::SurfaceMesh m = param_grid(
      n, n, [](double u, double v) { return Eigen::Vector3d(u, v, 0.0); }, 83);
  rm::GeodesicNetwork net(m);
  std::vector<std::pair<int, int>> pairs{{vid(0, 0, n), vid(n - 1, n - 1, n)},
                                         {vid(0, n - 1, n), vid(n - 1, 0, n)},
                                         {vid(0, 5, n), vid(n - 1, 12, n)},
                                         {vid(2, 0, n), vid(15, n - 1, n)},
                                         {vid(0, 0, n), vid(n - 1, 10, n)}};
  for (const auto& [a, b] : pairs) net.add_path(a, b);
  net.shorten();
  for (size_t i = 0; i < pairs.size(); ++i) {
    const rm::GeodesicPath p = net.path(static_cast<int>(i));
    check_path(m, p, pairs[i].first, pairs[i].second);
    const double straight = (m.vertices[pairs[i].second] - m.vertices[pairs[i].first]).norm();
    if (p.converged) {
      EXPECT_NEAR(p.length_m, straight, 1e-9);
    }
  }
}

TEST(GeodesicNetwork, SameVertexAndCapStopSafely) {
  const int n = 12;
  const rm::SurfaceMesh m = param_grid(
      n, n, [](double u, double v) { return Eigen::Vector3d(u, v, 0.1 * u * v); }, 89);
  const rm::GeodesicPath same = rm::geodesic(m, 5, 5);
  EXPECT_EQ(same.points.size(), 1u);
  EXPECT_EQ(same.length_m, 0.0);
  EXPECT_TRUE(same.converged);
  rm::GeodesicOptions opt;
  opt.max_flips = 1;
  const rm::GeodesicPath capped = rm::geodesic(m, vid(0, 1, n), vid(n - 1, n - 2, n), opt);
  check_path(m, capped, vid(0, 1, n), vid(n - 1, n - 2, n));
  EXPECT_FALSE(capped.converged);
  EXPECT_LE(capped.flips, 1);
}

TEST(GeodesicInput, InvalidInputThrows) {
  const rm::SurfaceMesh grid = param_grid(
      4, 4, [](double u, double v) { return Eigen::Vector3d(u, v, 0.0); }, 1);
  EXPECT_THROW(rm::geodesic(grid, -1, 3), std::invalid_argument);
  EXPECT_THROW(rm::geodesic(grid, 0, 16), std::invalid_argument);
  EXPECT_THROW(rm::GeodesicNetwork(rm::SurfaceMesh{}), std::invalid_argument);

  rm::SurfaceMesh bad_index = grid;
  bad_index.triangles.emplace_back(0, 1, 99);
  EXPECT_THROW(rm::GeodesicNetwork{bad_index}, std::invalid_argument);

  rm::SurfaceMesh degenerate;
  degenerate.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}, {0, 1, 0}};
  degenerate.triangles = {{0, 1, 3}, {1, 2, 3}, {0, 2, 1}};
  EXPECT_THROW(rm::GeodesicNetwork{degenerate}, std::invalid_argument);

  rm::SurfaceMesh fin;  // three triangles on one edge
  fin.vertices = {{0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {0.5, -1, 0}, {0.5, 0, 1}};
  fin.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  try {
    rm::GeodesicNetwork net(fin);
    FAIL() << "non-manifold edge accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("non-manifold"), std::string::npos) << e.what();
  }

  rm::SurfaceMesh flipped;  // neighbours with opposite orientation
  flipped.vertices = {{0, 0, 0}, {1, 0, 0}, {0.5, 1, 0}, {0.5, -1, 0}};
  flipped.triangles = {{0, 1, 2}, {0, 1, 3}};
  EXPECT_THROW(rm::GeodesicNetwork{flipped}, std::invalid_argument);

  rm::SurfaceMesh bowtie;  // two triangles sharing only vertex 0
  bowtie.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {-1, 0, 0}, {-1, -1, 0}};
  bowtie.triangles = {{0, 1, 2}, {0, 3, 4}};
  EXPECT_THROW(rm::GeodesicNetwork{bowtie}, std::invalid_argument);

  rm::SurfaceMesh nan_vertex = grid;
  nan_vertex.vertices[3].x() = std::nan("");
  EXPECT_THROW(rm::GeodesicNetwork{nan_vertex}, std::invalid_argument);

  // An unreferenced vertex is allowed but not reachable.
  rm::SurfaceMesh lonely = grid;
  lonely.vertices.emplace_back(5, 5, 5);
  rm::GeodesicNetwork net(lonely);
  EXPECT_THROW(net.add_path(0, 16), std::invalid_argument);
  EXPECT_THROW(net.path(0), std::out_of_range);
}
