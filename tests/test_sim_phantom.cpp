// The digital phantom's geometry and ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "sim/phantom.h"
#include "sim/truth.h"

using namespace robus::sim;

TEST(Phantom, SizeAndFrameAreAsDocumented) {
  Phantom ph;
  // Roughly 30 cm left-right, 35 cm head-to-toe, apex ~16.5 cm above the table.
  EXPECT_NEAR(ph.half_width(0.0, true) + ph.half_width(0.0, false), 0.294, 0.01);
  EXPECT_DOUBLE_EQ(2.0 * ph.options().half_length, 0.35);
  EXPECT_NEAR(ph.skin_height(0.0, 0.0), 0.165, 0.005);
  EXPECT_LT(ph.skin_height(0.0, -0.17), ph.skin_height(0.0, 0.17));  // chest higher than pelvis
  // Asymmetric: not mirror-symmetric in x.
  EXPECT_GT(std::abs(ph.skin_height(0.12, -0.09) - ph.skin_height(-0.12, -0.09)), 0.003);
  EXPECT_FALSE(ph.in_footprint(0.2, 0.0));
  EXPECT_FALSE(ph.inside_body({0.0, 0.2, 0.0}));
  EXPECT_TRUE(ph.inside_body({0.0, 0.1, 0.0}));
}

TEST(Phantom, SkinIsCurvedWithFlanksNotADome) {
  Phantom ph;
  // The normal turns from vertical on top to nearly horizontal on the flanks.
  EXPECT_GT(ph.skin_normal(0.0, -0.1).y(), 0.95);
  EXPECT_LT(ph.skin_normal(0.14, -0.05).y(), 0.5);
  // The cross-section is flatter on top than an ellipse (exponent 2.4 > 2).
  const double w = ph.half_width(0.0, true), h = ph.skin_height(0.0, 0.0);
  const double ellipse = h * std::sqrt(1.0 - 0.25);
  EXPECT_GT(ph.skin_height(0.5 * w, 0.0), ellipse);
}

TEST(Phantom, LesionsLieInsideTheirOrgansAndHaveTheirSizes) {
  Phantom ph;
  bool found = false;
  for (const auto& l : ph.lesions()) {
    const Ellipsoid* host = nullptr;
    for (const auto& o : ph.organs())
      if (o.name == l.organ) host = &o;
    ASSERT_NE(host, nullptr) << l.name;
    // Points on the lesion's surface are inside the host organ and inside the body.
    std::mt19937 rng(1);
    std::normal_distribution<double> g;
    for (int i = 0; i < 500; ++i) {
      Eigen::Vector3d d(g(rng), g(rng), g(rng));
      const Eigen::Vector3d p = l.center + 0.5 * l.diameter * d.normalized();
      EXPECT_TRUE(host->contains(p)) << l.name;
      EXPECT_GT(ph.depth_below_skin(p), 0.02) << l.name;
    }
    EXPECT_EQ(ph.tissue_at(l.center), l.tissue);
    if (l.name == "hepatic_metastasis") {
      found = true;
      EXPECT_EQ(l.kind, "echogenic");
      EXPECT_DOUBLE_EQ(l.diameter, 0.020);
      EXPECT_NEAR(l.volume() * 1e6, 4.19, 0.005);  // cm^3, the paper's nominal sphere
    }
  }
  EXPECT_TRUE(found);
}

TEST(Phantom, RibBoundaryArchesMeetAtTheXiphoidAndDescendLaterally) {
  Phantom ph;
  const auto left = ph.rib_boundary(false), right = ph.rib_boundary(true);
  ASSERT_GT(left.size(), 20u);
  ASSERT_GT(right.size(), 20u);
  EXPECT_EQ(left.front(), right.front());  // both start at the xiphoid on the midline
  EXPECT_NEAR(left.front().z(), ph.options().xiphoid_z, 1e-12);
  for (std::size_t i = 1; i < right.size(); ++i) EXPECT_LT(right[i].z(), right[i - 1].z());
  EXPECT_LT(right.back().z(), 0.0);
  EXPECT_GT(right.back().x(), 0.1);
  EXPECT_LT(left.back().x(), -0.1);
  const double len = polyline_length(left) + polyline_length(right);
  std::printf("rib boundary length: left %.1f mm, right %.1f mm\n", polyline_length(left) * 1e3,
              polyline_length(right) * 1e3);
  EXPECT_GT(len, 0.3);
  // Every boundary point lies on the skin.
  for (const auto& p : right) EXPECT_NEAR(p.y(), ph.skin_height(p.x(), p.z()), 1e-12);
}

TEST(Phantom, StiffnessIsHighOverTheRibsAndBonesAreThere) {
  Phantom ph;
  int checked = 0;
  for (double x = -0.12; x <= 0.12; x += 0.02) {
    const double b = ph.rib_margin_z(x);
    if (b + 0.015 > ph.options().half_length || b - 0.015 < -ph.options().half_length) continue;
    const double rib = ph.contact_stiffness(x, b + 0.015), soft = ph.contact_stiffness(x, b - 0.015);
    EXPECT_LT(soft / rib, 0.8 * 0.3) << x;  // far below the paper's 0.8 threshold
    ++checked;
  }
  EXPECT_GT(checked, 8);
  // Bone under the rib region at the rib depth, none below the margin.
  int bone_above = 0, bone_below = 0;
  const double d = ph.options().skin_to_bone + ph.options().rib_radius;
  for (double z = -0.15; z < 0.17; z += 0.001) {
    const double x = 0.06;
    const Eigen::Vector3d p(x, ph.skin_height(x, z) - d, z);
    const bool bone = ph.is_bone(p);
    (ph.over_ribs(x, z) ? bone_above : bone_below) += bone;
  }
  EXPECT_GT(bone_above, 40);
  EXPECT_EQ(bone_below, 0);
}

TEST(Phantom, SkinMeshMatchesTheSurfaceAndItsArea) {
  Phantom ph;
  const SkinMesh m = ph.skin_mesh();
  for (std::size_t i = 0; i < m.vertices.size(); i += 97) {
    const auto& v = m.vertices[i];
    if (!ph.in_footprint(v.x(), v.z())) continue;
    EXPECT_NEAR(v.y(), ph.skin_height(v.x(), v.z()), 1e-9);
    EXPECT_GT(m.normals[i].dot(ph.skin_normal(v.x(), v.z())), 0.98);
  }
  const double coarse = ph.skin_mesh(120, 140).area(), fine = m.area();
  std::printf("skin area %.2f cm^2 (coarse mesh %.2f)\n", fine * 1e4, coarse * 1e4);
  EXPECT_NEAR(coarse, fine, 0.003 * fine);
}

TEST(Phantom, RaycastHitsTheSkin) {
  Phantom ph;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ux(-0.12, 0.12), uz(-0.16, 0.16);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector3d target(ux(rng), 0.0, uz(rng));
    const Eigen::Vector3d origin(0.0, 0.62, -0.30);
    const Eigen::Vector3d dir = (target - origin).normalized();
    auto hit = ph.raycast(origin, dir, 3.0);
    ASSERT_TRUE(hit.has_value());
    if (std::abs(hit->point.z()) < ph.options().half_length - 1e-3) {
      EXPECT_NEAR(hit->point.y(), ph.skin_height(hit->point.x(), hit->point.z()), 1e-5);
    }
    EXPECT_LT(hit->normal.dot(dir), 0.0);
  }
  EXPECT_FALSE(ph.raycast({0.5, 0.5, 0.0}, Eigen::Vector3d::UnitY(), 3.0).has_value());
}

TEST(Phantom, TruthJsonCarriesTheFigures) {
  Phantom ph;
  const auto j = phantom_truth(ph);
  EXPECT_EQ(j["lesions"].size(), ph.lesions().size());
  EXPECT_GT(j["rib_boundary"]["length_m"]["total"].get<double>(), 0.3);
  const auto& grid = j["stiffness"]["grid"];
  EXPECT_EQ(grid["k_N_per_m"].size(), grid["z_m"].size());
  EXPECT_EQ(grid["k_N_per_m"][0].size(), grid["x_m"].size());
  EXPECT_GT(j["skin"]["area_m2"].get<double>(), 0.1);
}

// phantom-sim mesh-error: a mesh on the true skin is 0 away, one lifted 1.5 mm along the normals
// 1.5 mm outside, one sunk 1 mm inside; the cut end faces and the table junction are left out.
TEST(Phantom, MeshSkinErrorMeasuresTheDistanceOnTheSupportedRegion) {
  const robus::sim::Phantom ph;
  std::vector<Eigen::Vector3d> on, out, in, off;
  for (double x = -0.12; x <= 0.12; x += 0.0137)
    for (double z = -0.165; z <= 0.165; z += 0.0113) {
      if (!ph.in_footprint(x, z) || ph.skin_height(x, z) < 0.02) continue;
      const Eigen::Vector3d p = ph.skin_point(x, z), n = ph.skin_normal(x, z);
      on.push_back(p);
      out.push_back(p + 0.0015 * n);
      in.push_back(p - 0.001 * n);
    }
  off.push_back(Eigen::Vector3d(0.0, 0.05, 0.2));     // beyond the cut end
  off.push_back(Eigen::Vector3d(0.0, 0.005, 0.0));    // at the table
  ASSERT_GT(on.size(), 300u);
  const auto e0 = robus::sim::mesh_skin_error(ph, on);
  EXPECT_EQ(e0.supported, on.size());
  EXPECT_LT(e0.p95_abs_m, 0.1e-3);  // the skin mesh's facets against its own vertices' surface
  const auto e1 = robus::sim::mesh_skin_error(ph, out);
  EXPECT_NEAR(e1.mean_abs_m, 1.5e-3, 0.1e-3);
  EXPECT_NEAR(e1.mean_signed_m, 1.5e-3, 0.1e-3);
  const auto e2 = robus::sim::mesh_skin_error(ph, in);
  EXPECT_NEAR(e2.mean_signed_m, -1.0e-3, 0.1e-3);
  const auto e3 = robus::sim::mesh_skin_error(ph, off);
  EXPECT_EQ(e3.vertices, 2u);
  EXPECT_EQ(e3.supported, 0u);
}
