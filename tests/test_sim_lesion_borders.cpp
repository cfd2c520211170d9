// Where the B-mode simulator draws each kind of lesion's border against the truth sphere, on
// single frames through the lesion's centre (generated lesions, fixed seeds): the mean grey level
// against the distance from the centre, for the near wall (toward the probe), the far wall and
// the sides, and on it the edge where calipers go (docs/volume.md, "Where the edge of a lesion
// lies").
#include <gtest/gtest.h>

#include <cstdio>

#include "lesion_sweep.h"

using namespace robus;

namespace {

enum Sector { kNear, kFar, kSide, kSectors };
const char* const kSectorNames[] = {"near wall", "far wall", "sides"};

// Mean grey level in 0.25 mm rings around the lesion's centre, per sector, over frames of
// `seeds` speckle realisations.
struct RingProfile {
  static constexpr double kBin = 0.25;  // mm
  std::vector<double> sum[kSectors], count[kSectors];
  double mean(int s, int b) const { return count[s][b] > 0 ? sum[s][b] / count[s][b] : std::nan(""); }
  int bins() const { return static_cast<int>(sum[0].size()); }
};

RingProfile ring_profile(const sim::Phantom& ph, const test::LesionPlacement& at, const Eigen::Vector3d& c,
                         double r_max_mm, int seeds) {
  RingProfile p;
  const int nb = static_cast<int>(r_max_mm / RingProfile::kBin) + 1;
  for (int s = 0; s < kSectors; ++s) { p.sum[s].assign(nb, 0.0); p.count[s].assign(nb, 0.0); }
  const Eigen::Isometry3d pose = test::probe_over(ph, at);
  const Eigen::Vector3d beam = -(pose.linear().col(2));  // toward depth
  for (int seed = 1; seed <= seeds; ++seed) {
    sim::BModeSimulator sim(ph, sim::ProbeGeometry{}, static_cast<std::uint64_t>(seed));
    cv::Mat img;
    sim.render(pose, 0, img);
    const Eigen::Matrix4d m = test::image_to_reference_mm(sim, pose);
    for (int row = 0; row < img.rows; ++row)
      for (int col = 0; col < img.cols; ++col) {
        if (!sim.fan_mask().at<std::uint8_t>(row, col)) continue;
        const Eigen::Vector3d q = (m * Eigen::Vector4d(col, row, 0, 1)).head<3>() - 1000.0 * c;
        const double r = q.norm();
        const int b = static_cast<int>(r / RingProfile::kBin);
        if (b >= nb) continue;
        const double along = r > 0 ? q.dot(beam) / r : 0.0;
        const int sector = along < -0.707 ? kNear : along > 0.707 ? kFar : kSide;
        p.sum[sector][b] += img.at<std::uint8_t>(row, col);
        p.count[sector][b] += 1;
      }
  }
  return p;
}

struct Edge {
  double inside = 0, outside = 0, half_level_mm = 0, crest_mm = std::nan(""), crest_level = 0;
};

// The interior level (r < 0.5 R), the surroundings' (R + 2 .. R + 5 mm), the last crossing
// of the half-level from the interior's side before the surroundings, and the brightest ring
// within 2.5 mm of R (a wall or border echo when it stands above both sides).
Edge edge_of(const RingProfile& p, int s, double R) {
  Edge e;
  std::vector<double> in, out;
  for (int b = 0; b < p.bins(); ++b) {
    const double r = (b + 0.5) * RingProfile::kBin, v = p.mean(s, b);
    if (!std::isfinite(v)) continue;
    if (r < 0.5 * R) in.push_back(v);
    if (r > R + 2.0 && r < R + 5.0) out.push_back(v);
  }
  std::sort(in.begin(), in.end());
  std::sort(out.begin(), out.end());
  e.inside = in[in.size() / 2];
  e.outside = out[out.size() / 2];
  const double half = 0.5 * (e.inside + e.outside);
  const bool rising = e.outside > e.inside;
  double best = -1;
  for (int b = 1; b < p.bins(); ++b) {
    const double r0 = (b - 0.5) * RingProfile::kBin, r1 = (b + 0.5) * RingProfile::kBin;
    const double v0 = p.mean(s, b - 1), v1 = p.mean(s, b);
    if (!std::isfinite(v0) || !std::isfinite(v1) || r1 > R + 4.0) continue;
    if (r0 > 0.5 * R && ((rising && v0 < half && v1 >= half) || (!rising && v0 > half && v1 <= half)))
      e.half_level_mm = r0 + (half - v0) / (v1 - v0) * (r1 - r0);
    if (std::abs(r1 - R) < 2.5 && v1 > best) { best = v1; e.crest_mm = r1; }
  }
  e.crest_level = best;
  if (!(best > std::max(e.inside, e.outside) + 0.1 * std::abs(e.outside - e.inside))) e.crest_mm = std::nan("");
  return e;
}

}  // namespace

// Every kind's border echo (a cyst's wall) is centred on the true sphere at the near and the
// far wall, within 0.6 mm (the rings are 0.25 mm; the crest is the brightest ring's outer
// radius). The displayed half-level between inside and outside is not: log compression of the
// blurred edge puts it outside a bright lesion and well inside a dark one (docs/volume.md).
// A cyst is anechoic with posterior enhancement, a hypoechoic lesion darker than its liver.
TEST(SimLesionBorders, BorderEchoesLieOnTheTrueSphere) {
  const test::LesionPlacement at;
  for (const char* kind : {"echogenic", "hypoechoic", "cyst"}) {
    for (double d : {0.012, 0.020}) {
      Eigen::Vector3d c;
      const sim::Phantom ph = test::phantom_with_lesion(kind, d, at, &c);
      const double R = 500.0 * d;
      const RingProfile p = ring_profile(ph, at, c, R + 8.0, 4);
      Edge e[kSectors];
      for (int s = 0; s < kSectors; ++s) {
        e[s] = edge_of(p, s, R);
        std::printf("%-10s %2.0f mm %-9s inside %5.1f outside %5.1f  half-level at R%+5.2f mm  crest %s%+5.2f (%.0f)\n",
                    kind, 1000 * d, kSectorNames[s], e[s].inside, e[s].outside, e[s].half_level_mm - R,
                    std::isfinite(e[s].crest_mm) ? "R" : "-", std::isfinite(e[s].crest_mm) ? e[s].crest_mm - R : 0.0,
                    e[s].crest_level);
      }
      for (int s : {kNear, kFar}) {
        ASSERT_TRUE(std::isfinite(e[s].crest_mm)) << kind << " " << kSectorNames[s];
        EXPECT_NEAR(e[s].crest_mm, R, 0.6) << kind << " " << 1000 * d << " mm " << kSectorNames[s];
      }
      const std::string k = kind;
      if (k == "echogenic") {
        EXPECT_GT(e[kSide].inside, 1.2 * e[kSide].outside);
        EXPECT_GT(e[kSide].half_level_mm, R);
      } else {
        EXPECT_LT(e[kSide].half_level_mm, R - 0.5);
        EXPECT_LT(e[kSide].inside, (k == "cyst" ? 0.05 : 0.6) * e[kSide].outside) << kind;
      }
      if (k == "cyst") {
        EXPECT_GT(e[kFar].outside, e[kNear].outside + 15.0);  // posterior enhancement
      }
    }
  }
}
