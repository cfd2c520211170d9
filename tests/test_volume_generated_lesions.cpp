// segment-lesion on generated lesions of every kind and several sizes (fixed seeds): a phantom
// with one lesion in its liver, a transverse sweep of simulated B-mode frames over it compounded
// with the library (MAX and MEAN, linear, 0.5 mm, rib shadows left out), the seed 1-2 mm off the
// centre; the volume within 15 % and the equivalent diameter within 5 % of the truth sphere.
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "lesion_sweep.h"
#include "core/errors.h"
#include "volume/lesion_segmentation.h"

using namespace robus;

namespace {

struct Case {
  const char* kind;
  double diameter_m;
};

struct Measured {
  double volume_error = 0, diameter_mm = 0;
};

// segment-lesion on a lesion of `c` placed at `at`, its frames at poses_of(phantom) compounded
// with `compounding`, the seed `seed_offset_mm` off the centre; `with_coverage`: segment-lesion
// is given the sweep's coverage mask (compound --coverage).
template <typename Poses>
Measured measure_at(const Case& c, const test::LesionPlacement& at, volume::Compounding compounding,
                    const Eigen::Vector3d& seed_offset_mm, bool with_coverage, const char* label, Poses&& poses_of) {
  Eigen::Vector3d centre;
  const sim::Phantom ph = test::phantom_with_lesion(c.kind, c.diameter_m, at, &centre);
  const double R_mm = 500.0 * c.diameter_m;
  io::ImageFile coverage;
  const auto v = test::compound_sweep(ph, poses_of(ph), centre, compounding, R_mm + 9.0, 7, &coverage);
  volume::LesionSegmentationOptions o;
  if (with_coverage) o.coverage = &coverage;
  o.seed_mm = 1000.0 * centre + seed_offset_mm;
  o.roi_half_size_mm = R_mm + 8.0;
  const auto s = volume::segment_lesion(v, o);
  const double truth = M_PI / 6.0 * std::pow(100.0 * c.diameter_m, 3);
  Measured m;
  m.volume_error = s.mask_volume_cm3 / truth - 1.0;
  m.diameter_mm = s.equivalent_diameter_mm;
  std::printf("%-10s %2.0f mm %-4s%s%s: %.3f cm3 (truth %.3f, %+.1f %%), d_eq %.2f mm, border-echo rays %d/%d, limited %d\n",
              c.kind, 1000 * c.diameter_m, compounding == volume::Compounding::kMaximum ? "MAX" : "MEAN",
              with_coverage ? " + coverage" : "", label, s.mask_volume_cm3, truth, 100 * m.volume_error, s.equivalent_diameter_mm,
              s.boundary.rays_border_echo, s.boundary.rays, s.boundary.rays_limited);
  return m;
}

// The transverse sweep over the default placement (frames every 0.5 mm).
Measured measure(const Case& c, volume::Compounding compounding, const Eigen::Vector3d& seed_offset_mm,
                 bool with_coverage = false) {
  const test::LesionPlacement at;
  return measure_at(c, at, compounding, seed_offset_mm, with_coverage, "", [&](const sim::Phantom& ph) {
    return test::transverse_sweep_poses(ph, at, c.diameter_m / 2 + 0.008, 0.0005);
  });
}

}  // namespace

TEST(VolumeGeneratedLesions, EveryKindAndSizeInMaxAndMean) {
  const Case cases[] = {{"echogenic", 0.008}, {"echogenic", 0.012}, {"echogenic", 0.015},
                        {"hypoechoic", 0.008}, {"hypoechoic", 0.012}, {"hypoechoic", 0.015},
                        {"cyst", 0.008},       {"cyst", 0.012},       {"cyst", 0.015}};
  double sum = 0, worst = 0;
  int n = 0;
  for (const auto compounding : {volume::Compounding::kMaximum, volume::Compounding::kMean})
    for (const Case& c : cases) {
      // With the coverage mask, as compound --coverage writes it: MEAN leaves the 12 mm cyst's
      // fluid at grey 0, which the volume alone reads as "no ultrasound" (see below).
      const Measured m = measure(c, compounding, Eigen::Vector3d(1.5, -1.0, 1.0) * (c.diameter_m / 0.015), true);
      sum += std::abs(m.volume_error);
      worst = std::max(worst, std::abs(m.volume_error));
      ++n;
      EXPECT_LT(std::abs(m.volume_error), 0.15) << c.kind << " " << 1000 * c.diameter_m << " mm";
      EXPECT_NEAR(m.diameter_mm, 1000 * c.diameter_m, 0.05 * 1000 * c.diameter_m) << c.kind;
    }
  std::printf("generated lesions: %d cases, mean |volume error| %.1f %%, worst %.1f %%\n", n, 100 * sum / n, 100 * worst);
}

// MEAN compounds a cyst's fluid to grey 0, which the volume alone reads as "no ultrasound": the
// 12 mm cyst's fluid joins the rib shadows' gap and the seed is refused. With the coverage mask
// (compound --coverage) the fluid is imaged and the cyst is measured; the other cases are the
// same with it (MAX and the larger cysts keep their fluid above 0).
TEST(VolumeGeneratedLesions, CystFluidAtGreyZeroIsImagedWithTheCoverageMask) {
  const Case cyst{"cyst", 0.012};
  const Eigen::Vector3d offset = Eigen::Vector3d(1.5, -1.0, 1.0) * (cyst.diameter_m / 0.015);
  EXPECT_THROW(measure(cyst, volume::Compounding::kMean, offset), UsageError);
  const Measured m = measure(cyst, volume::Compounding::kMean, offset, true);
  EXPECT_LT(std::abs(m.volume_error), 0.15);
  EXPECT_NEAR(m.diameter_mm, 12.0, 0.6);
  for (const Case& c : {Case{"cyst", 0.015}, Case{"hypoechoic", 0.012}}) {
    const Eigen::Vector3d off = Eigen::Vector3d(1.5, -1.0, 1.0) * (c.diameter_m / 0.015);
    EXPECT_NEAR(measure(c, volume::Compounding::kMean, off, true).volume_error,
                measure(c, volume::Compounding::kMean, off).volume_error, 0.03) << c.kind;
  }
}

// Lesions of 25 and 30 mm at the same place reach the gallbladder, another anechoic structure
// next to the liver: a dark lesion's region must not leak into it.
TEST(VolumeGeneratedLesions, LargeLesionsNextToTheGallbladder) {
  const Case cases[] = {{"echogenic", 0.025}, {"hypoechoic", 0.025}, {"cyst", 0.025},
                        {"echogenic", 0.030}, {"hypoechoic", 0.030}, {"cyst", 0.030}};
  for (const Case& c : cases) {
    const Measured m = measure(c, volume::Compounding::kMaximum, Eigen::Vector3d(1.5, -1.0, 1.0), true);
    EXPECT_LT(std::abs(m.volume_error), 0.15) << c.kind << " " << 1000 * c.diameter_m << " mm";
  }
}

// A freehand-like pass (irregular steps, the probe wandering and tilted up to 12 degrees, fixed
// seed) over 12 mm lesions of every kind, MAX.
TEST(VolumeGeneratedLesions, FreehandLikeSweep) {
  const test::LesionPlacement at;
  for (const char* kind : {"echogenic", "hypoechoic", "cyst"}) {
    const Case c{kind, 0.012};
    const Measured m = measure_at(c, at, volume::Compounding::kMaximum, Eigen::Vector3d(1.2, -0.8, 0.8), true,
                                  " freehand-like", [&](const sim::Phantom& ph) {
      return test::freehand_sweep_poses(ph, at, c.diameter_m / 2 + 0.008, 11);
    });
    EXPECT_LT(std::abs(m.volume_error), 0.15) << kind;
    EXPECT_NEAR(m.diameter_mm, 12.0, 0.6) << kind;
  }
}

// A 12 mm lesion of every kind in the liver 2 mm beside the inferior vena cava's wall (anechoic,
// 24 mm wide, at the lesion's depth), transverse sweep, MAX, coverage mask: it must not run into
// the vessel. An echogenic lesion there touches the vessel's wall echo, as bright as itself, so
// every threshold's region leaks out of the ROI (seed level 133, the ROI boundary's 132): the
// radial boundary starts from the seed's ball, with the shape prior on every pass.
TEST(VolumeGeneratedLesions, NextToAVessel) {
  const sim::Phantom plain;
  const sim::Vessel* ivc = nullptr;
  for (const auto& vessel : plain.vessels())
    if (vessel.name == "ivc") ivc = &vessel;
  ASSERT_NE(ivc, nullptr);
  const double d = 0.012;
  const Eigen::Vector3d target(ivc->x + ivc->radius + 0.002 + d / 2, ivc->y, 0.025);
  // The skin position whose centre beam reaches the target (the beam follows the skin normal).
  test::LesionPlacement at;
  at.x_m = target.x();
  at.z_m = target.z();
  Eigen::Vector3d centre;
  for (int iteration = 0; iteration < 40; ++iteration) {  // damped: the skin normal turns with x and z
    const Eigen::Isometry3d pose = test::probe_over(plain, at);
    at.depth_m = (pose.translation().y() - target.y()) / pose.linear().col(2).y();
    centre = pose * Eigen::Vector3d(0.0, 0.0, -at.depth_m);
    at.x_m += 0.5 * (target.x() - centre.x());
    at.z_m += 0.5 * (target.z() - centre.z());
  }
  std::string organ = "none";
  for (const auto& o : plain.organs())
    if (o.contains(centre)) organ = o.name;
  const double gap_mm = 1000 * (std::hypot(centre.x() - ivc->x, centre.y() - ivc->y) - ivc->radius - d / 2);
  std::printf("lesion centre (%.1f, %.1f, %.1f) mm in the %s, %.1f mm deep, %.1f mm from the IVC's wall\n", 1000 * centre.x(),
              1000 * centre.y(), 1000 * centre.z(), organ.c_str(), 1000 * at.depth_m, gap_mm);
  ASSERT_EQ(organ, "liver");
  ASSERT_NEAR(gap_mm, 2.0, 0.5);
  for (const char* kind : {"echogenic", "hypoechoic", "cyst"}) {
    const Case c{kind, d};
    const Measured m = measure_at(c, at, volume::Compounding::kMaximum, Eigen::Vector3d(1.2, -0.8, 0.8), true,
                                  " next to the IVC", [&](const sim::Phantom& ph) {
      return test::transverse_sweep_poses(ph, at, c.diameter_m / 2 + 0.008, 0.0005);
    });
    EXPECT_LT(std::abs(m.volume_error), 0.15) << kind;
    EXPECT_NEAR(m.diameter_mm, 12.0, 0.6) << kind;
  }
}
