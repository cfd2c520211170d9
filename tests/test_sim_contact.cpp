// Tissue contact model: normal force from indentation and stiffness, the rib/soft contrast,
// damping, and the indentation-dependent tangential resistance behind force modulation.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "sim/phantom.h"
#include "sim/tissue_contact.h"

using namespace robus::sim;

namespace {

// Probe pose at skin point (x, z), face normal along the skin normal, array along +z
// (sagittal), the face centre `press` metres below the skin.
Eigen::Isometry3d pose_at(const Phantom& ph, double x, double z, double press) {
  const Eigen::Vector3d n = ph.skin_normal(x, z);
  Eigen::Vector3d t = Eigen::Vector3d::UnitZ() - n.z() * n;
  t.normalize();
  const Eigen::Vector3d b = n.cross(t);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = t;
  T.linear().col(1) = b;
  T.linear().col(2) = n;
  T.translation() = ph.skin_point(x, z) - press * n;
  return T;
}

TissueContactOptions flat_face() {
  TissueContactOptions o;
  o.face_radius_m = 0.0;
  return o;
}

}  // namespace

TEST(TissueContact, FlatFaceNormalForceIsStiffnessTimesIndentation) {
  Phantom ph;
  TissueContact c(ph, flat_face());
  const double x = 0.02, z = -0.06, d = 0.006;
  const auto& s = c.step(pose_at(ph, x, z, d), 1e-3);
  ASSERT_TRUE(s.in_contact);
  EXPECT_DOUBLE_EQ(s.contact_fraction, 1.0);
  const double expected = ph.contact_stiffness(x, z) * d;
  std::printf("flat face 6 mm over soft tissue: %.3f N (k*delta = %.3f N)\n", s.normal_force_N, expected);
  // The skin curves away under the 55 mm face, so the ends indent less than the centre.
  EXPECT_NEAR(s.normal_force_N, expected, 0.15 * expected);
  EXPECT_LT(s.normal_force_N, expected);
  // Force on the probe points out of the skin.
  EXPECT_GT(s.force_on_probe.dot(ph.skin_normal(x, z)), 0.99 * s.force_on_probe.norm());
}

TEST(TissueContact, RibsAreMuchStifferThanSoftTissue) {
  Phantom ph;
  TissueContact soft(ph, flat_face()), rib(ph, flat_face());
  const double d = 0.003;
  const double f_soft = soft.step(pose_at(ph, 0.04, -0.04, d), 1e-3).normal_force_N;
  const double f_rib = rib.step(pose_at(ph, 0.07, 0.10, d), 1e-3).normal_force_N;
  std::printf("3 mm indentation: soft %.2f N, rib %.2f N, ratio soft/rib %.3f\n", f_soft, f_rib, f_soft / f_rib);
  EXPECT_LT(f_soft / f_rib, 0.8 * 0.5);  // well below the paper's 0.8 threshold
}

TEST(TissueContact, NoContactAboveTheSkinAndPartialWhenTilted) {
  Phantom ph;
  TissueContact c(ph);
  const auto& s = c.step(pose_at(ph, 0.0, -0.05, -0.005), 1e-3);
  EXPECT_FALSE(s.in_contact);
  EXPECT_EQ(s.force_on_probe.norm(), 0.0);
  c.reset();
  Eigen::Isometry3d tilted = pose_at(ph, 0.0, -0.05, 0.002);
  tilted.linear() = tilted.linear() * Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitY()).toRotationMatrix();
  const auto& p = c.step(tilted, 1e-3);
  EXPECT_GT(p.contact_fraction, 0.0);
  EXPECT_LT(p.contact_fraction, 0.8);
}

TEST(TissueContact, DampingResistsPressingAndNeverPulls) {
  Phantom ph;
  TissueContact c(ph, flat_face());
  c.step(pose_at(ph, 0.0, -0.05, 0.004), 1e-3);
  const double pressing = c.step(pose_at(ph, 0.0, -0.05, 0.005), 1e-3).normal_force_N;  // 1 m/s in
  TissueContact q(ph, flat_face());
  q.step(pose_at(ph, 0.0, -0.05, 0.005), 1e-3);
  const double still = q.step(pose_at(ph, 0.0, -0.05, 0.005), 1e-3).normal_force_N;
  EXPECT_GT(pressing, still + 0.5 * 40.0 * 1.0 * 0.9);
  // Fast withdrawal: damping would pull; the model clamps at zero instead.
  TissueContact w(ph, flat_face());
  w.step(pose_at(ph, 0.0, -0.05, 0.004), 1e-3);
  const auto& s = w.step(pose_at(ph, 0.0, -0.05, 0.0001), 1e-4);
  EXPECT_GE(s.force_on_probe.dot(s.contact_normal), -1e-9);
}

TEST(TissueContact, TangentialResistanceGrowsWithIndentation) {
  // Drag the probe 20 mm along the skin at 10 mm/s at two indentations and measure the
  // tangential resistance once sliding: pressing hard makes sliding much harder.
  Phantom ph;
  double resist[2];
  const double presses[2] = {0.003, 0.015};
  for (int k = 0; k < 2; ++k) {
    TissueContact c(ph, flat_face());
    double sum = 0.0;
    int n = 0, slipping = 0;
    for (int i = 0; i <= 2000; ++i) {
      const double x = -0.01 + 1e-5 * i;
      const auto& s = c.step(pose_at(ph, x, -0.05, presses[k]), 1e-3);
      if (i > 1000) {
        const Eigen::Vector3d f = s.force_on_probe - s.force_on_probe.dot(s.contact_normal) * s.contact_normal;
        sum += f.norm();
        ++n;
        slipping += s.slipping;
      }
    }
    resist[k] = sum / n;
    EXPECT_GT(slipping, n / 2);  // steady sliding: the anchor slides most steps
  }
  std::printf("sliding resistance: %.2f N at 3 mm, %.2f N at 15 mm\n", resist[0], resist[1]);
  EXPECT_GT(resist[1], 5.0 * resist[0]);
  EXPECT_LT(resist[0], 0.6);
}

TEST(TissueContact, StaticProbeIsHeldUntilBreakaway) {
  // A small tangential displacement from rest is resisted elastically without slipping.
  Phantom ph;
  TissueContact c(ph, flat_face());
  c.step(pose_at(ph, 0.0, -0.05, 0.012), 1e-3);
  const auto& s = c.step(pose_at(ph, 0.0005, -0.05, 0.012), 1e-3);
  EXPECT_FALSE(s.slipping);
  EXPECT_GT(s.breakaway_N, 1.5);
}
