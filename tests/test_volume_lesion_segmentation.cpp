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

}  // namespace

TEST(VolumeLesionSegmentation, TwentyMillimetreSphereInSpeckle) {
  Eigen::Vector3d c;
  const auto v = sphere_volume(10.0, 0.5, 11, &c);
  LesionSegmentationOptions o;
  o.seed_mm = c + Eigen::Vector3d(2, -1, 1);  // a seed off the centre still works
  const auto s = segment_lesion(v, o);
  const double truth = 4.0 / 3.0 * M_PI * 1.0;  // cm3
  std::printf("sphere r=10 mm: mask %.3f cm3 (truth %.3f), bbox %.3f cm3, d_eq %.2f mm\n", s.mask_volume_cm3, truth,
              s.bbox_volume_cm3, s.equivalent_diameter_mm);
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
// seen from one direction) still segments the lesion: the flood restarts from the
// best-enclosed voxel within the seed radius.
TEST(VolumeLesionSegmentation, SeedOnAShadowLineInsideTheLesion) {
  Eigen::Vector3d c;
  auto v = sphere_volume(10.0, 0.5, 13, &c);
  // A 1.5 mm dark slab through the centre, across the whole volume (x = const).
  for (int z = 0; z < v.size[2]; ++z)
    for (int y = 0; y < v.size[1]; ++y)
      for (int x = 0; x < v.size[0]; ++x) {
        const double px = v.origin.x() + v.spacing.x() * x;
        if (std::abs(px - c.x()) <= 0.75)
          v.voxels[x + v.size[0] * (y + static_cast<std::size_t>(v.size[1]) * z)] = 20;
      }
  LesionSegmentationOptions o;
  o.seed_mm = c;
  const auto s = segment_lesion(v, o);
  const double truth = 4.0 / 3.0 * M_PI * 1.0;
  std::printf("sphere with a shadow line: mask %.3f cm3 (truth %.3f less the slab)\n", s.mask_volume_cm3, truth);
  // One half of the sphere (the flood cannot cross the dark slab), at least.
  EXPECT_GT(s.mask_volume_cm3, 0.4 * truth);
  EXPECT_LT(s.mask_volume_cm3, 1.1 * truth);
  EXPECT_FALSE(s.touches_roi_boundary);
}
