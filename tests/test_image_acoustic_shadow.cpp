// The image-based acoustic shadow measure: its 1-D rule, the fan estimated from the imaged
// area, and simulated B-mode frames over the ribs and over soft tissue against the phantom's
// geometric shadow truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "image/acoustic_shadow.h"
#include "sim/bmode.h"
#include "sim/bone_shadow.h"
#include "sim/phantom.h"

using namespace robus;

TEST(AcousticShadow, BoneShadowsButNotFluidOrSilence) {
  image::ShadowOptions o;
  std::vector<std::uint8_t> out;
  // Speckle, a bone echo at 40, black to the end: shadowed from 41 on.
  std::vector<float> bone(200, 80.0f);
  bone[40] = 210.0f;
  for (int i = 41; i < 200; ++i) bone[i] = 1.0f;
  image::shadowed_samples(bone, o, out);
  EXPECT_EQ(out[40], 0);
  EXPECT_EQ(out[41], 255);
  EXPECT_EQ(out[199], 255);
  EXPECT_EQ(out[39], 0);
  // A vessel: a bright wall, 25 dark samples, a bright back wall, tissue again: not a shadow.
  std::vector<float> fluid(200, 80.0f);
  fluid[60] = 200.0f;
  for (int i = 61; i < 86; ++i) fluid[i] = 2.0f;
  fluid[86] = 190.0f;
  image::shadowed_samples(fluid, o, out);
  for (auto m : out) EXPECT_EQ(m, 0);
  // Dark without a reflector above (no contact, or dark tissue): not a shadow.
  std::vector<float> silent(200, 80.0f);
  for (int i = 100; i < 200; ++i) silent[i] = 0.0f;
  image::shadowed_samples(silent, o, out);
  for (auto m : out) EXPECT_EQ(m, 0);
  // A long dark run ending before the bottom (>= min_run_px) counts.
  std::vector<float> deep(200, 80.0f);
  deep[50] = 220.0f;
  for (int i = 51; i < 51 + 45; ++i) deep[i] = 0.0f;
  image::shadowed_samples(deep, o, out);
  EXPECT_EQ(out[60], 255);
  EXPECT_EQ(out[150], 0);
}

TEST(AcousticShadow, EstimatesTheFanOfTheSimulatedProbe) {
  const sim::Phantom ph;
  const sim::BModeSimulator sim(ph);
  const cv::Mat& m = sim.fan_mask();
  const std::vector<std::uint8_t> mask(m.datastart, m.dataend);
  const auto fan = image::estimate_fan(mask, m.cols, m.rows);
  ASSERT_TRUE(fan.valid);
  const auto& g = sim.geometry();
  const double s = sim.spacing_x_m();
  // The apex lies R above the face centre: pixel ((W-1)/2, (z_top - R) / s).
  const double z_top = g.radius_m * (1.0 - std::cos(0.5 * g.fov_rad));
  EXPECT_NEAR(fan.apex_x, 0.5 * (m.cols - 1), 1.0);
  EXPECT_NEAR(fan.apex_y, (z_top - g.radius_m) / s, 2.0);
  EXPECT_NEAR(fan.angle_max * 180 / M_PI, 30.0, 0.5);
  EXPECT_NEAR(fan.angle_min * 180 / M_PI, -30.0, 0.5);
  EXPECT_NEAR(fan.r_max * s, g.radius_m + g.depth_m, 0.002);
  // A rectangle (linear probe) has no fan.
  std::vector<std::uint8_t> rect(100 * 80, 0);
  for (int r = 5; r < 95; ++r)
    for (int c = 10; c < 70; ++c) rect[r * 80 + c] = 255;
  EXPECT_FALSE(image::estimate_fan(rect, 80, 100).valid);
}

namespace {

// The probe pressed 3 mm into the skin at (x, z): n the skin normal, b projected from `nominal`
// (head to toe: a transverse image; right to left: a sagittal one).
Eigen::Isometry3d probe_at(const sim::Phantom& ph, double x, double z, const Eigen::Vector3d& nominal) {
  const Eigen::Vector3d n = ph.skin_normal(x, z);
  Eigen::Vector3d b = nominal - nominal.dot(n) * n;
  b.normalize();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = b.cross(n);
  T.linear().col(1) = b;
  T.linear().col(2) = n;
  T.translation() = ph.skin_point(x, z) - 0.003 * n;
  return T;
}

}  // namespace

TEST(AcousticShadow, AgreesWithTheGeometricTruthOnSimulatedFrames) {
  const sim::Phantom ph;
  sim::BModeSimulator sim(ph);
  const cv::Mat& m = sim.fan_mask();
  const std::vector<std::uint8_t> mask(m.datastart, m.dataend);
  const auto fan = image::estimate_fan(mask, m.cols, m.rows);
  cv::Mat frame;
  std::vector<std::uint8_t> shadow;
  struct Case { double x, z; bool sagittal; const char* where; double min_truth, max_truth; };
  // Transverse over the right ribs and across the costal margin (part of the fan on the ribs);
  // sagittal over the lower abdomen, where the spine shadows the deep part of the fan.
  for (const Case& c : {Case{0.08, 0.06, false, "over the ribs", 0.4, 1.0},
                        Case{0.06, 0.02, false, "across the margin", 0.1, 0.5},
                        Case{0.09, -0.10, true, "lower right (spine deep)", 0.1, 0.5},
                        Case{-0.05, -0.12, true, "lower left (spine deep)", 0.1, 0.5}}) {
    const auto pose = probe_at(ph, c.x, c.z, c.sagittal ? -Eigen::Vector3d::UnitX() : -Eigen::Vector3d::UnitZ());
    sim.render(pose, 3, frame);
    const std::vector<std::uint8_t> pixels(frame.datastart, frame.dataend);
    const auto st = image::detect_acoustic_shadow(pixels.data(), frame.cols, frame.rows, mask, {}, &shadow, &fan);
    const auto truth = sim::bone_shadow_truth(ph, sim.geometry(), pose, sim.image_to_probe(), sim.spacing_x_m(),
                                              frame.cols, frame.rows);
    long tp = 0, fp = 0, fn = 0, nt = 0, nf = 0;
    for (std::size_t k = 0; k < mask.size(); ++k) {
      if (!mask[k] || !truth.fan[k]) continue;
      ++nf;
      const bool a = shadow[k] != 0, b = truth.shadow[k] != 0;
      nt += b;
      tp += a && b;
      fp += a && !b;
      fn += !a && b;
    }
    const double tf = static_cast<double>(nt) / nf;
    const double dice = tp + fp + fn > 0 ? 2.0 * tp / (2.0 * tp + fp + fn) : 1.0;
    std::printf("%s: measured %.1f %%, truth %.1f %%, Dice %.3f\n", c.where, 100 * st.fraction(), 100 * tf, dice);
    EXPECT_GE(tf, c.min_truth) << c.where;
    EXPECT_LE(tf, c.max_truth) << c.where;
    EXPECT_NEAR(st.fraction(), tf, 0.08) << c.where;
    if (nt > 1000) {
      EXPECT_GT(dice, 0.85) << c.where;
    }
  }
}
