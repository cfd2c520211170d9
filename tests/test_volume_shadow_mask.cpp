// Acoustic shadows found along the scan lines (volume/shadow_mask.h) on generated frames with
// a fixed seed: a curvilinear fan with a rib shadow and its penumbra, a probe edge without
// contact, an anechoic cyst with tissue behind it; a linear array; and the per-frame masks in
// compounding.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "volume/compounding.h"
#include "volume/reconstruction.h"
#include "volume/shadow_mask.h"

using namespace robus::volume;

namespace {

constexpr int kW = 256, kH = 256;
constexpr double kPixelMm = 0.765;
const double kDeg = M_PI / 180.0;

// The robus B-mode fan: apex 51 px above the image, radii 59..255 px, +-30 degrees.
struct Fan {
  double ax = 127.5, ay = -51.0, r0 = 59.0, r1 = 255.0, half = 30.0 * kDeg;
  bool inside(int x, int y, double* angle, double* radius) const {
    const double dx = x - ax, dy = y - ay;
    *radius = std::hypot(dx, dy);
    *angle = std::atan2(dx, dy);
    return *radius >= r0 && *radius <= r1 && std::abs(*angle) <= half;
  }
};

struct Frame {
  std::vector<std::uint8_t> footprint, pixels;
  std::vector<std::uint8_t> shadow, penumbra, contact_lost, cyst, near_edge;  // ground truth
};

// Speckle-like tissue (grey 40..140), a rib at -10..-4 degrees whose shadow starts at 100 px
// from the apex, a 0.6 degree penumbra either side at a fifth of the tissue level, no contact
// beyond +26 degrees, and an anechoic cyst (grey 3) at +10 degrees with tissue behind it.
Frame make_fan_frame(unsigned seed) {
  const Fan fan;
  Frame f;
  const std::size_t n = static_cast<std::size_t>(kW) * kH;
  for (auto* v : {&f.footprint, &f.pixels, &f.shadow, &f.penumbra, &f.contact_lost, &f.cyst, &f.near_edge}) v->assign(n, 0);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> speckle(40, 140);
  const double cyst_x = fan.ax + 140 * std::sin(10 * kDeg), cyst_y = fan.ay + 140 * std::cos(10 * kDeg);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      double a, r;
      if (!fan.inside(x, y, &a, &r)) continue;
      const std::size_t i = static_cast<std::size_t>(y) * kW + x;
      f.footprint[i] = 1;
      double v = speckle(rng);
      const double deg = a / kDeg;
      if (deg > 26.0) {
        v = 0;
        f.contact_lost[i] = 1;
      } else if (r >= 95 && r < 100 && deg >= -10.6 && deg <= -3.4) {
        v = 220;  // the rib's surface
      } else if (r >= 100 && deg >= -10 && deg <= -4) {
        v = 0;
        f.shadow[i] = 1;
      } else if (r >= 100 && ((deg >= -10.6 && deg < -10) || (deg > -4 && deg <= -3.4))) {
        v *= 0.2;
        f.penumbra[i] = 1;
      } else if (std::hypot(x - cyst_x, y - cyst_y) <= 12) {
        v = 3;
        f.cyst[i] = 1;
      }
      // Pixels within the shadow margin (1.5 mm) plus a pixel of the shadows and the lost contact.
      const double reach = (1.5 / kPixelMm + 1.0) / std::max(r, 1.0) / kDeg;
      if ((r >= 99 && deg >= -10.6 - reach && deg <= -3.4 + reach) || deg > 26.0 - reach - 0.3) f.near_edge[i] = 1;
      f.pixels[i] = static_cast<std::uint8_t>(std::lround(v));
    }
  return f;
}

double share(const std::vector<std::uint8_t>& where, const std::vector<std::uint8_t>& mask, bool left_out) {
  std::size_t n = 0, hit = 0;
  for (std::size_t i = 0; i < where.size(); ++i)
    if (where[i]) { ++n; hit += left_out ? mask[i] == 0 : mask[i] != 0; }
  return n ? double(hit) / n : 0.0;
}

}  // namespace

TEST(VolumeShadowMask, FanGeometryFromTheFootprint) {
  const Frame f = make_fan_frame(1);
  const BeamGeometry g = beam_geometry_from_footprint(f.footprint, kW, kH);
  ASSERT_TRUE(g.fan);
  std::printf("apex (%.2f, %.2f) px, angles %.2f..%.2f deg, radii %.1f..%.1f px\n", g.apex[0], g.apex[1], g.angle_min / kDeg,
              g.angle_max / kDeg, g.radius_min, g.radius_max);
  EXPECT_NEAR(g.apex[0], 127.5, 1.0);
  EXPECT_NEAR(g.apex[1], -51.0, 2.0);
  EXPECT_NEAR(g.angle_min / kDeg, -30.0, 1.0);
  EXPECT_NEAR(g.angle_max / kDeg, 30.0, 1.0);
}

TEST(VolumeShadowMask, RibShadowPenumbraAndLostContactLeftOut) {
  const Frame f = make_fan_frame(7);
  const ShadowDetector d(f.footprint, kW, kH, kPixelMm);
  std::vector<std::uint8_t> mask(f.footprint.size());
  const std::size_t left_out = d.mask_frame(f.pixels.data(), mask.data());
  std::vector<std::uint8_t> tissue(f.footprint.size(), 0);
  std::size_t out_of_footprint = 0, counted = 0;
  for (std::size_t i = 0; i < tissue.size(); ++i) {
    tissue[i] = f.footprint[i] && !f.shadow[i] && !f.penumbra[i] && !f.contact_lost[i] && !f.cyst[i] && !f.near_edge[i];
    out_of_footprint += !f.footprint[i] && mask[i];
    counted += f.footprint[i] && !mask[i];
  }
  std::printf("left out: shadow %.4f, penumbra %.4f, no contact %.4f; kept: tissue %.4f, cyst %.4f\n", share(f.shadow, mask, true),
              share(f.penumbra, mask, true), share(f.contact_lost, mask, true), share(tissue, mask, false), share(f.cyst, mask, false));
  EXPECT_GE(share(f.shadow, mask, true), 0.99);
  EXPECT_GE(share(f.penumbra, mask, true), 0.97);
  EXPECT_EQ(share(f.contact_lost, mask, true), 1.0);
  EXPECT_GE(share(tissue, mask, false), 0.995);  // tissue away from the shadows' margins is kept
  EXPECT_EQ(share(f.cyst, mask, false), 1.0);    // tissue behind it: not a shadow
  EXPECT_EQ(out_of_footprint, 0u);
  EXPECT_EQ(left_out, counted);
}

TEST(VolumeShadowMask, FrameWithoutEchoesIsAllShadow) {
  const Frame f = make_fan_frame(3);
  const ShadowDetector d(f.footprint, kW, kH, kPixelMm);
  const std::vector<std::uint8_t> black(f.footprint.size(), 0);
  std::vector<std::uint8_t> mask(f.footprint.size(), 1);
  std::size_t footprint = 0;
  for (auto v : f.footprint) footprint += v;
  EXPECT_EQ(d.mask_frame(black.data(), mask.data()), footprint);
  for (auto v : mask) ASSERT_EQ(v, 0);
}

TEST(VolumeShadowMask, LinearArrayColumnsAreTheBeams) {
  // A 200 x 150 rectangle of speckle with a 20-column shadow below row 60.
  std::vector<std::uint8_t> footprint(static_cast<std::size_t>(kW) * kH, 0), px(footprint.size(), 0);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> speckle(40, 140);
  for (int y = 20; y < 170; ++y)
    for (int x = 30; x < 230; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * kW + x;
      footprint[i] = 1;
      px[i] = (x >= 100 && x < 120 && y >= 60) ? 0 : static_cast<std::uint8_t>(speckle(rng));
    }
  const ShadowDetector d(footprint, kW, kH, 0.2, ShadowOptions{});
  EXPECT_FALSE(d.geometry().fan);
  std::vector<std::uint8_t> mask(footprint.size());
  d.mask_frame(px.data(), mask.data());
  std::size_t shadow_kept = 0, tissue_lost = 0;
  for (int y = 20; y < 170; ++y)
    for (int x = 30; x < 230; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * kW + x;
      if (x >= 100 && x < 120 && y >= 60) shadow_kept += mask[i];
      // 1.5 mm margin = 7.5 columns at 0.2 mm.
      else if ((x < 92 || x >= 128 || y < 60) && !mask[i]) ++tissue_lost;
    }
  EXPECT_EQ(shadow_kept, 0u);
  EXPECT_EQ(tissue_lost, 0u);
}

TEST(VolumeCompounding, PerFrameMaskLeavesItsPixelsOut) {
  // One plane of 50 x 40 pixels at 0.25 mm; the frame's own mask keeps the left half only.
  std::vector<std::uint8_t> px(50 * 40, 100), left(50 * 40, 0);
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 25; ++x) left[static_cast<std::size_t>(y) * 50 + x] = 1;
  Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
  m.topLeftCorner<3, 3>() *= 0.25;
  for (auto comp : {Compounding::kMean, Compounding::kMaximum}) {
    CompoundOptions o;
    o.compounding = comp;
    std::vector<FrameToInsert> frames{{px.data(), m, left.data()}};
    Volume v = output_geometry(frames, 50, 40, o);
    insert_frames(&v, frames, 50, 40, o);
    std::size_t filled = 0, right_half = 0;
    for (int y = 0; y < v.size[1]; ++y)
      for (int x = 0; x < v.size[0]; ++x) {
        const bool a = v.accumulation[static_cast<std::size_t>(y) * v.size[0] + x] > 0;
        filled += a;
        right_half += a && x * 0.5 > 24 * 0.25 + 0.25;
      }
    // Pixels 0..24 (0..6 mm) reach voxels 0..12.
    EXPECT_EQ(filled, 13u * 20u) << compounding_name(comp);
    EXPECT_EQ(right_half, 0u) << compounding_name(comp);
  }
}
