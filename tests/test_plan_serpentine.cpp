// Algorithm 1 on the phantom's skin: legs, geodesic lengths, transducer frames, timing and the
// footprint coverage of the sweep.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "mesh/geodesic.h"
#include "mesh/surface_query.h"
#include "plan/serpentine.h"
#include "sim/phantom.h"

using namespace robus;

namespace {

struct Skin {
  mesh::SurfaceMesh surface;
  std::vector<Eigen::Vector3d> normals;
};

const Skin& skin() {
  static const Skin s = [] {
    sim::Phantom ph;
    // The top of the phantom only (above 2 cm), as a camera and Poisson would give it.
    const sim::SkinMesh m = ph.skin_mesh(200, 175);
    Skin out;
    std::vector<int> remap(m.vertices.size(), -1);
    for (const auto& t : m.triangles) {
      bool keep = true;
      for (int k = 0; k < 3; ++k) keep &= m.vertices[t[k]].y() > 0.02;
      if (!keep) continue;
      Eigen::Vector3i nt;
      for (int k = 0; k < 3; ++k) {
        if (remap[t[k]] < 0) {
          remap[t[k]] = static_cast<int>(out.surface.vertices.size());
          out.surface.vertices.push_back(m.vertices[t[k]]);
          out.normals.push_back(m.normals[t[k]]);
        }
        nt[k] = remap[t[k]];
      }
      out.surface.triangles.push_back(nt);
    }
    return out;
  }();
  return s;
}

}  // namespace

TEST(Serpentine, SagittalLegsAlternateAndAreGeodesics) {
  const auto& s = skin();
  const double w = 0.045;
  const auto legs = plan::plan_serpentine(s.surface, plan::sagittal_axes(w));
  // Bands of w from the head: floor((zmax - zmin) / w) lateral legs, connecting legs between.
  int lateral = 0;
  for (std::size_t i = 0; i < legs.size(); ++i) {
    const auto& l = legs[i];
    EXPECT_EQ(l.kind == plan::Leg::Kind::kLateral, i % 2 == 0) << i;
    EXPECT_TRUE(l.path.converged) << i;
    EXPECT_LE(l.path.length_m, l.path.dijkstra_length_m + 1e-12) << i;
    if (l.kind != plan::Leg::Kind::kLateral) continue;
    // Lateral legs alternate right-to-left and left-to-right, from the head down.
    const double dx = l.path.points.back().x() - l.path.points.front().x();
    EXPECT_LT(lateral % 2 == 0 ? dx : -dx, -0.2) << i;
    ++lateral;
  }
  EXPECT_EQ(lateral, 7);  // 0.35 m / 0.045 m bands, the last partial band left out
  for (std::size_t i = 2; i < legs.size(); i += 2)
    EXPECT_LT(legs[i].path.points.front().z(), legs[i - 2].path.points.front().z());
}

TEST(Serpentine, FramesFollowTheSurfaceAndTimingFollowsTheSpeed) {
  const auto& s = skin();
  const mesh::MeshSurface surface(s.surface.vertices, s.surface.triangles, s.normals);
  const auto axes = plan::sagittal_axes(0.045);
  const auto legs = plan::plan_serpentine(s.surface, axes);
  plan::PathOptions po;
  po.binormal_nominal = axes.u_lat;
  const auto path = plan::build_path(legs, surface, po);
  sim::Phantom ph;
  double max_angle = 0.0;
  for (std::size_t i = 0; i < path.waypoints.size(); ++i) {
    const auto& w = path.waypoints[i];
    const Eigen::Matrix3d R = w.orientation.toRotationMatrix();
    const Eigen::Vector3d t = R.col(0), b = R.col(1), n = R.col(2);
    EXPECT_NEAR((b.cross(n) - t).norm(), 0.0, 1e-9);  // t = b x n
    EXPECT_NEAR(b.dot(n), 0.0, 1e-9);
    EXPECT_LT(b.dot(axes.u_lat), 1.0 + 1e-9);
    EXPECT_GT(b.dot(axes.u_lat), 0.0);  // b is the nominal direction projected
    max_angle = std::max(max_angle, std::acos(std::min(1.0, n.dot(ph.skin_normal(w.position.x(), w.position.z())))));
    EXPECT_DOUBLE_EQ(w.force_N, 15.0);
    if (i) {
      const double ds = (w.position - path.waypoints[i - 1].position).norm();
      EXPECT_LE(ds, (w.t_s - path.waypoints[i - 1].t_s) * po.speed_m_per_s + 1e-6);
      EXPECT_GT(w.t_s, path.waypoints[i - 1].t_s);
    }
  }
  std::printf("serpentine: %zu waypoints, %.3f m, %.1f s; normal vs true skin normal max %.2f deg\n",
              path.waypoints.size(), path.length_m, path.duration_s, max_angle * 57.2958);
  EXPECT_LT(max_angle * 57.2958, 3.0);
  EXPECT_NEAR(path.duration_s, path.length_m / 0.01, 1e-9);
}

TEST(Serpentine, FootprintsCoverTheSurfaceAwayFromTheBorder) {
  const auto& s = skin();
  const mesh::MeshSurface surface(s.surface.vertices, s.surface.triangles, s.normals);
  // Bands of w = 35 mm swept by the 45 mm face of the simulated probe (overlapping bands).
  const double w = 0.035, face = 0.045;
  for (int variant = 0; variant < 3; ++variant) {
    const bool literal = variant == 0;
    for (const char* axis : {"sagittal", "transverse"}) {
      auto axes = std::string(axis) == "sagittal" ? plan::sagittal_axes(w) : plan::transverse_axes(w);
      axes.centre_slab_fraction = literal ? 0.0 : 0.1;
      if (variant == 2) axes.band_metric = plan::SerpentineOptions::BandMetric::kSurface;
      const auto legs = plan::plan_serpentine(s.surface, axes);
      plan::PathOptions po;
      po.binormal_nominal = axes.u_lat;
      const auto path = plan::build_path(legs, surface, po);
      const double cov = plan::footprint_coverage(surface, path, face, face);
      static const char* const kVariant[] = {"(paper's bands)", "(centre slab)", "(surface bands, centre slab)"};
      std::printf("coverage %s %s: %.2f %% of the area %.0f mm from the border (%zu legs)\n", axis,
                  kVariant[variant], 100 * cov, face * 1e3, legs.size());
      // The sagittal sweep covers >= 98 % with the paper's bands. The transverse one needs
      // surface bands: with the paper's, its bands are slabs of x, and on the steep flanks a
      // slab of 35 mm in x is far more than 45 mm of skin, so neighbouring legs leave gaps.
      if (std::string(axis) == "sagittal" || variant == 2) EXPECT_GE(cov, 0.98);
      else EXPECT_GE(cov, 0.75);
    }
  }
}

TEST(Serpentine, RefusesAWidthWiderThanTheMesh) {
  EXPECT_THROW(plan::plan_serpentine(skin().surface, plan::sagittal_axes(0.5)), std::invalid_argument);
  EXPECT_THROW(plan::plan_serpentine(skin().surface, plan::sagittal_axes(0.0)), std::invalid_argument);
}
