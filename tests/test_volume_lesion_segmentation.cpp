// segment-lesion on generated volumes (fixed seed): an echogenic sphere in speckled tissue.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/errors.h"
#include "io/image_file.h"
#include "test_support.h"
#include "volume/lesion_segmentation.h"

using namespace robus::volume;

namespace {

robus::io::ImageFile sphere_volume(double radius_mm, double spacing, unsigned seed, Eigen::Vector3d* centre) {
  robus::io::ImageFile v;
  const int n = static_cast<int>(std::round(50.0 / spacing));
  v.size = {n, n, n};
  v.spacing = Eigen::Vector3d::Constant(spacing);
  v.origin = Eigen::Vector3d(-12.0, 30.0, 100.0);
  *centre = v.origin + Eigen::Vector3d(24.3, 25.1, 26.2);
  v.voxels.resize(v.voxel_count());
  std::mt19937 rng(seed);
  std::normal_distribution<double> tissue(80, 18), lesion(150, 25);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const Eigen::Vector3d p = v.origin + spacing * Eigen::Vector3d(x, y, z);
        const double val = (p - *centre).norm() <= radius_mm ? lesion(rng) : tissue(rng);
        v.voxels[x + n * (y + static_cast<std::size_t>(n) * z)] = static_cast<std::uint8_t>(std::clamp(val, 1.0, 255.0));
      }
  return v;
}

// Calls paint(p, &voxel) on every voxel of `v` (z, y, x order), p its centre in mm (isotropic
// spacing, as sphere_volume makes).
template <typename Paint>
void paint_voxels(robus::io::ImageFile* v, Paint&& paint) {
  for (int z = 0; z < v->size[2]; ++z)
    for (int y = 0; y < v->size[1]; ++y)
      for (int x = 0; x < v->size[0]; ++x)
        paint(Eigen::Vector3d(v->origin + v->spacing.x() * Eigen::Vector3d(x, y, z)),
              &v->voxels[x + v->size[0] * (y + static_cast<std::size_t>(v->size[1]) * z)]);
}

}  // namespace

TEST(VolumeLesionSegmentation, TwentyMillimetreSphereInSpeckle) {
  Eigen::Vector3d c;
  const auto v = sphere_volume(10.0, 0.5, 11, &c);
  LesionSegmentationOptions o;
  o.seed_mm = c + Eigen::Vector3d(2, -1, 1);  // a seed off the centre still works
  const auto s = segment_lesion(v, o);
  const double truth = 4.0 / 3.0 * M_PI * 1.0;  // cm3
  std::printf("sphere r=10 mm: mask %.3f cm3 (truth %.3f), bbox %.3f cm3, d_eq %.2f mm, %d of %d rays on a crest\n",
              s.mask_volume_cm3, truth, s.bbox_volume_cm3, s.equivalent_diameter_mm, s.boundary.rays_border_echo, s.boundary.rays);
  EXPECT_NEAR(s.mask_volume_cm3, truth, 0.10 * truth);
  EXPECT_NEAR(s.equivalent_diameter_mm, 20.0, 1.0);
  EXPECT_NEAR(s.bbox_volume_cm3, 8.0, 1.2);  // the 2 cm cube around the sphere
  EXPECT_LT((s.centroid_mm - c).norm(), 0.5);
  EXPECT_FALSE(s.touches_roi_boundary);
}

TEST(VolumeLesionSegmentation, RefusesSeedOutsideTheVolume) {
  Eigen::Vector3d c;
  const auto v = sphere_volume(5.0, 1.0, 2, &c);
  LesionSegmentationOptions o;
  o.seed_mm = c + Eigen::Vector3d(100, 0, 0);
  EXPECT_THROW(segment_lesion(v, o), robus::Error);
}

TEST(VolumeLesionSegmentation, MprPictureIsWritten) {
  Eigen::Vector3d c;
  const auto v = sphere_volume(6.0, 1.0, 5, &c);
  LesionSegmentationOptions o;
  o.seed_mm = c;
  o.roi_half_size_mm = 15;
  const auto s = segment_lesion(v, o);
  const auto dir = robus::test::scratch_dir("lesion");
  const std::string png = (dir / "mpr.png").string();
  write_mpr_png(png, v, s, o, true);
  const std::string bytes = robus::test::read_file(png);
  ASSERT_GT(bytes.size(), 100u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
}

// A seed that falls on a dark shadow line through the lesion (a rib's shadow in a robot sweep
// seen from one direction) still segments the lesion, at least on its side of the line: the
// flood restarts from the best-enclosed voxel within the seed radius, and the radial scout
// starts past the line. (compound leaves such shadows out, so they reach the segmentation as
// empty voxels: see EmptySlabThroughTheLesionIsBridged.)
TEST(VolumeLesionSegmentation, SeedOnAShadowLineInsideTheLesion) {
  Eigen::Vector3d c;
  auto v = sphere_volume(10.0, 0.5, 13, &c);
  // A 1.5 mm dark slab through the centre, across the whole volume (x = const).
  paint_voxels(&v, [&](const Eigen::Vector3d& p, std::uint8_t* voxel) {
    if (std::abs(p.x() - c.x()) <= 0.75) *voxel = 20;
  });
  LesionSegmentationOptions o;
  o.seed_mm = c;
  const auto s = segment_lesion(v, o);
  const double truth = 4.0 / 3.0 * M_PI * 1.0;
  std::printf("sphere with a shadow line: mask %.3f cm3 (truth %.3f less the slab)\n", s.mask_volume_cm3, truth);
  // At least the part on the seed's side (the flood cannot cross the dark slab; the rays along
  // it end there); not empty, no leak.
  EXPECT_GT(s.mask_volume_cm3, 0.25 * truth);
  EXPECT_LT(s.mask_volume_cm3, 1.1 * truth);
  EXPECT_FALSE(s.touches_roi_boundary);
}

// What compound makes of a shadow: no data. A 2 mm empty slab through the lesion is no edge:
// the rays cross it and the whole lesion is found.
TEST(VolumeLesionSegmentation, EmptySlabThroughTheLesionIsBridged) {
  Eigen::Vector3d c;
  auto v = sphere_volume(10.0, 0.5, 17, &c);
  paint_voxels(&v, [&](const Eigen::Vector3d& p, std::uint8_t* voxel) {
    if (std::abs(p.x() - (c.x() + 3.0)) <= 1.0) *voxel = 0;
  });
  LesionSegmentationOptions o;
  o.seed_mm = c;
  const auto s = segment_lesion(v, o);
  const double truth = 4.0 / 3.0 * M_PI * 1.0;
  std::printf("sphere with an empty slab: mask %.3f cm3 (truth %.3f), grown %.3f cm3\n", s.mask_volume_cm3, truth, s.grown_volume_cm3);
  EXPECT_NEAR(s.mask_volume_cm3, truth, 0.10 * truth);
  EXPECT_TRUE(s.boundary.applied);
}

// A thin dark cut inside the lesion (tissue grey, 1.5 mm, off the centre: a gap between sweep
// legs or a missed penumbra) is a weaker step than the lesion's edge: the lesion is whole.
TEST(VolumeLesionSegmentation, ThinDarkCutInsideTheLesionIsBridged) {
  Eigen::Vector3d c;
  auto v = sphere_volume(10.0, 0.5, 19, &c);
  std::mt19937 rng(3);
  std::normal_distribution<double> tissue(80, 18);
  paint_voxels(&v, [&](const Eigen::Vector3d& p, std::uint8_t* voxel) {
    if (std::abs(p.x() - (c.x() + 4.0)) <= 0.75 && (p - c).norm() <= 10.0)
      *voxel = static_cast<std::uint8_t>(std::clamp(tissue(rng), 1.0, 255.0));
  });
  LesionSegmentationOptions o;
  o.seed_mm = c;
  const auto s = segment_lesion(v, o);
  const double truth = 4.0 / 3.0 * M_PI * 1.0;
  std::printf("sphere with a dark cut: mask %.3f cm3 (truth %.3f), grown %.3f cm3, %d of %d rays on a crest\n", s.mask_volume_cm3,
              truth, s.grown_volume_cm3, s.boundary.rays_border_echo, s.boundary.rays);
  EXPECT_NEAR(s.mask_volume_cm3, truth, 0.10 * truth);
}

namespace {

// A lesion as the B-mode simulator's volumes show it: interior 96, liver 74, the edge blurred
// (sigma 0.8 mm) under a border echo (+30 grey levels, sigma 0.6 mm) centred on the interface,
// voxel noise sd 16 -- the half-level of such an edge lies about a millimetre outside the
// interface, the crest on it.
robus::io::ImageFile border_echo_sphere(unsigned seed, Eigen::Vector3d* centre) {
  robus::io::ImageFile v;
  const int n = 100;
  v.size = {n, n, n};
  v.spacing = Eigen::Vector3d::Constant(0.5);
  v.origin = Eigen::Vector3d(30.0, 50.0, -10.0);
  *centre = v.origin + Eigen::Vector3d(25.2, 24.6, 25.9);
  v.voxels.resize(v.voxel_count());
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, 16);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const double r = (v.origin + 0.5 * Eigen::Vector3d(x, y, z) - *centre).norm();
        const double mean = 74 + 22 * 0.5 * std::erfc((r - 10.0) / (0.8 * M_SQRT2)) + 30 * std::exp(-(r - 10.0) * (r - 10.0) / (2 * 0.36));
        v.voxels[x + n * (y + static_cast<std::size_t>(n) * z)] = static_cast<std::uint8_t>(std::clamp(mean + noise(rng), 1.0, 255.0));
      }
  return v;
}

}  // namespace

// The grown region ends on the border echo's outer flank (about +25 % in volume); the radial
// boundary puts the edge on the crest.
TEST(VolumeLesionSegmentation, BorderEchoCrestIsTheBoundary) {
  Eigen::Vector3d c;
  const auto v = border_echo_sphere(21, &c);
  LesionSegmentationOptions o;
  o.seed_mm = c + Eigen::Vector3d(1.5, -1.0, 2.0);  // a seed off the centre
  const auto s = segment_lesion(v, o);
  const double truth = 4.0 / 3.0 * M_PI * 1.0;
  std::printf("border-echo sphere: mask %.3f cm3 (truth %.3f), grown %.3f cm3, %d of %d rays on a crest, d_eq %.2f mm\n",
              s.mask_volume_cm3, truth, s.grown_volume_cm3, s.boundary.rays_border_echo, s.boundary.rays, s.equivalent_diameter_mm);
  EXPECT_TRUE(s.boundary.applied);
  EXPECT_GT(s.boundary.rays_border_echo, s.boundary.rays / 2);
  EXPECT_NEAR(s.mask_volume_cm3, truth, 0.07 * truth);
  EXPECT_LT((s.centroid_mm - c).norm(), 0.5);
  EXPECT_GT(s.grown_volume_cm3, 1.15 * truth);  // what the grown region alone would report
  o.boundary = LesionSegmentationOptions::Boundary::kGrown;
  EXPECT_NEAR(segment_lesion(v, o).mask_volume_cm3, s.grown_volume_cm3, 1e-9);
}

// The echo rides on the blurred step, whose slope pulls its crest about 0.2 mm into the bright
// interior (on this profile: 22 grey levels of contrast, echo +30, sigma 0.6 mm): the crest as
// found under-measures by about 5 %; moved back by the pull, the edge is on the interface.
TEST(VolumeLesionSegmentation, BorderEchoCrestPulledByTheStepIsMovedBack) {
  Eigen::Vector3d c;
  const auto v = border_echo_sphere(23, &c);
  LesionSegmentationOptions o;
  o.seed_mm = c + Eigen::Vector3d(-1.0, 1.5, 1.0);
  const double truth = 4.0 / 3.0 * M_PI * 1.0;
  const auto corrected = segment_lesion(v, o);
  o.radial.correct_crest_pull_bright = false;
  const auto as_found = segment_lesion(v, o);
  std::printf("border-echo sphere: crest as found %.3f cm3 (%+.1f %%), moved back by the pull %.3f cm3 (%+.1f %%), truth %.3f\n",
              as_found.mask_volume_cm3, 100 * (as_found.mask_volume_cm3 / truth - 1), corrected.mask_volume_cm3,
              100 * (corrected.mask_volume_cm3 / truth - 1), truth);
  EXPECT_LT(as_found.mask_volume_cm3, 0.97 * truth);
  EXPECT_NEAR(corrected.mask_volume_cm3, truth, 0.03 * truth);
  EXPECT_NEAR(corrected.equivalent_diameter_mm, 20.0, 0.2);
}

// An echogenic sphere (r 8 mm, grey 150 without speckle) merged with a wall as bright as itself
// (a vessel's wall echo: 7 mm thick, cutting 1 mm into the sphere) that runs to the ROI's sides:
// the seed's level is the ROI boundary's, so every threshold's region leaks out of the ROI. The
// grown boundary refuses (exit 1 in the tool); the radial one starts from the seed's ball and
// the shape prior ends the rays that run into the wall.
TEST(VolumeLesionSegmentation, LesionTouchingAWallAsBrightAsItself) {
  Eigen::Vector3d c;
  auto v = sphere_volume(8.0, 0.5, 5, &c);
  paint_voxels(&v, [&](const Eigen::Vector3d& p, std::uint8_t* voxel) {
    if ((p - c).norm() <= 8.0 || (p.x() >= c.x() + 7.0 && p.x() <= c.x() + 14.0)) *voxel = 150;
  });
  LesionSegmentationOptions o;
  o.seed_mm = c + Eigen::Vector3d(-1.0, 0.5, -0.5);
  o.roi_half_size_mm = 16.0;
  o.boundary = LesionSegmentationOptions::Boundary::kGrown;
  EXPECT_THROW(segment_lesion(v, o), robus::RuntimeFailure);
  o.boundary = LesionSegmentationOptions::Boundary::kRadial;
  const auto s = segment_lesion(v, o);
  const double truth = 4.0 / 3.0 * M_PI * 0.512;  // cm3, the sphere
  std::printf("sphere against a bright wall: mask %.3f cm3 (truth %.3f), grown region %s, %d rays limited\n",
              s.mask_volume_cm3, truth, s.grown_region.c_str(), s.boundary.rays_limited);
  EXPECT_EQ(s.grown_region, "seed ball");
  EXPECT_TRUE(s.boundary.applied);
  EXPECT_NEAR(s.mask_volume_cm3, truth, 0.15 * truth);
}
