// trim-scan on a synthetic scan with a known structure: an area scanned forward and back along the
// same line (the way back is redundant), a sliding transition, a second area. Images depend on the
// probe position, so similar poses give similar dHashes - unless the images are made to differ.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/errors.h"
#include "scan/trim.h"
#include "sim/expert.h"
#include "sim/phantom.h"

using namespace robus;

namespace {

constexpr int kW = 32, kH = 32;

// x of the probe (m) and whether it presses, at time t; z = 0 for area A, 0.1 for area B.
struct Probe {
  double x, z, force;
};
Probe probe_at(double t) {
  if (t < 2.0) return {0.0, 0.0, 0.0};                                  // in the air
  if (t < 12.0) return {0.01 * (t - 2.0), 0.0, 10.0};                  // A forward
  if (t < 22.0) return {0.1 - 0.01 * (t - 12.0), 0.0, 10.0};           // A back (redundant)
  if (t < 26.0) return {0.0, 0.025 * (t - 22.0), 3.0};                 // sliding transition
  return {0.01 * (t - 26.0), 0.1, 10.0};                               // B
}

io::Session synthetic_scan(bool images_differ) {
  io::Session s;
  s.probe_pose = io::PoseStream{};
  s.wrench = io::WrenchStream{};
  s.ultrasound = io::UltrasoundStream{};
  auto& u = *s.ultrasound;
  u.width = kW;
  u.height = kH;
  u.spacing_x_m = u.spacing_y_m = 1e-3;
  std::mt19937 rng(5);
  const double T = 36.0;
  for (int k = 0; k * 0.01 < T; ++k) {
    const double t = k * 0.01;
    const Probe p = probe_at(t);
    s.probe_pose->t.push_back(t);
    s.probe_pose->position.push_back({p.x, 0.0, p.z});
    // Probe z (the face normal, away from the tissue) along +y: the probe presses down.
    s.probe_pose->orientation.push_back(Eigen::Quaterniond(Eigen::AngleAxisd(-M_PI / 2, Eigen::Vector3d::UnitX())));
    s.probe_pose->status.push_back(1);
  }
  for (int k = 0; k * 0.001 < T; ++k) {
    const double t = k * 0.001;
    s.wrench->t.push_back(t);
    s.wrench->force.push_back({0.0, -probe_at(t).force, 0.0});  // pressing down (-y) on the tissue
    s.wrench->torque.push_back(Eigen::Vector3d::Zero());
  }
  for (int k = 0; k * 0.1 < T; ++k) {
    const double t = k * 0.1;
    const Probe p = probe_at(t);
    u.t.push_back(t);
    for (int r = 0; r < kH; ++r)
      for (int c = 0; c < kW; ++c) {
        double v = 128 + 100 * std::sin(2 * M_PI * (c / 32.0 + p.x / 0.04) + (p.z > 0.05 ? 1.5 * r / 32.0 : 0.0));
        if (images_differ) v = std::uniform_int_distribution<int>(0, 255)(rng);
        u.pixels.push_back(static_cast<std::uint8_t>(std::clamp(v, 0.0, 255.0)));
      }
  }
  s.annotations = {{2.0, 22.0, "liver", "sagittal", "area A"}, {26.0, 36.0, "kidney", "sagittal", "area B"}};
  return s;
}

double removed_time(const scan::TrimResult& r, const std::string& kind) {
  double d = 0;
  for (const auto& s : r.removed)
    if (s.kind == kind) d += s.t_end_s - s.t_start_s;
  return d;
}

}  // namespace

TEST(ScanTrim, DropsTransitionsAndTheRedundantWayBack) {
  const auto s = synthetic_scan(false);
  scan::TrimOptions o;
  const auto r = scan::trim_scan(s, {}, o, "synthetic.h5");
  EXPECT_NEAR(r.full_time_s, 36.0, 0.02);
  EXPECT_NEAR(removed_time(r, "transition"), 6.0, 1e-6);      // [0, 2] and [22, 26]
  // The way back re-images the way forward: all but the first seconds after the turn go.
  EXPECT_GE(removed_time(r, "redundant"), 7.0);
  EXPECT_LE(removed_time(r, "redundant"), 9.0);
  double kept_a = 0, kept_b = 0;
  for (const auto& k : r.kept) (k.organ == "liver" ? kept_a : kept_b) += k.t_end_s - k.t_start_s;
  EXPECT_GE(kept_a, 10.0);
  EXPECT_LE(kept_a, 13.0);
  EXPECT_NEAR(kept_b, 10.0, 1e-6);
  // One bridge: lift 40 mm, through the air, approach.
  ASSERT_EQ(r.bridges.size(), 1u);
  EXPECT_NEAR(r.scan_time_s, kept_a + kept_b, 1e-6);
  EXPECT_GT(r.trimmed_time_s, r.scan_time_s + 3.0 - 1e-6);
  // Every area is still covered by the kept poses.
  ASSERT_EQ(r.coverage.size(), 2u);
  EXPECT_GE(r.coverage[0].covered_fraction, 0.99);
  EXPECT_DOUBLE_EQ(r.coverage[1].covered_fraction, 1.0);
  // Distances: full path = 0.1 + 0.1 (area A) + 0.1 (slide) + 0.1 (B).
  EXPECT_NEAR(r.full_distance_m, 0.4, 0.002);
  // Trimmed: the kept contact path (A forward + the kept start of the way back, B) plus the bridge.
  const double kept_path = 0.1 + 0.01 * (kept_a - 10.0) + 0.1;
  EXPECT_NEAR(r.trimmed_distance_m, kept_path + r.bridge_distance_m, 0.005);
  EXPECT_GT(r.bridge_distance_m, 0.08 + 0.1);  // lift + approach + at least the 10 cm between the areas
}

TEST(ScanTrim, TheTrimmedSessionIsContinuousAndTheBridgeLiftsOff) {
  const auto s = synthetic_scan(false);
  scan::TrimOptions o;
  const auto r = scan::trim_scan(s, {}, o, "synthetic.h5");
  const io::Session& t = r.trimmed;
  EXPECT_EQ(io::validate(t), "");
  ASSERT_TRUE(t.probe_pose && t.wrench && t.ultrasound);
  const auto& p = *t.probe_pose;
  // Strictly increasing time, no gap longer than 1.5 pose periods (continuous).
  for (std::size_t i = 1; i < p.size(); ++i) {
    ASSERT_GT(p.t[i], p.t[i - 1]);
    ASSERT_LT(p.t[i] - p.t[i - 1], 0.015) << "at " << p.t[i];
  }
  for (std::size_t i = 1; i < t.wrench->size(); ++i) ASSERT_LT(t.wrench->t[i] - t.wrench->t[i - 1], 0.0015);
  EXPECT_NEAR(p.t.back(), r.trimmed_time_s, 0.02);
  // The bridge is annotated and in the metadata.
  const auto& b = r.bridges[0];
  bool annotated = false;
  for (const auto& a : t.annotations) annotated |= a.plane == "bridge" && std::abs(a.t_start - b.trimmed_t_start_s) < 1e-9;
  EXPECT_TRUE(annotated);
  EXPECT_EQ(t.metadata.at("trim")["segments"].size(), r.kept.size() + r.bridges.size());
  // Mid-bridge: at least the 40 mm lift above the skin (+y, the probe's z), no force, and
  // no image frames; the positions never jump more than a few mm per sample.
  double max_lift = 0, max_force = 0;
  std::size_t frames_in_bridge = 0;
  const double b0 = b.trimmed_t_start_s + 1.2, b1 = b.trimmed_t_start_s + 2.0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (p.t[i] > b0 && p.t[i] < b1) max_lift = std::max(max_lift, p.position[i].y());
    if (i) {
      ASSERT_LT((p.position[i] - p.position[i - 1]).norm(), 0.004) << "jump at " << p.t[i];
    }
  }
  for (std::size_t i = 0; i < t.wrench->size(); ++i)
    if (t.wrench->t[i] > b0 && t.wrench->t[i] < b1) max_force = std::max(max_force, t.wrench->force[i].norm());
  for (double ti : t.ultrasound->t) frames_in_bridge += ti > b0 && ti < b1;
  EXPECT_GE(max_lift, 0.04 - 1e-6);  // the lift, then an arc above it
  EXPECT_LT(max_force, 1e-9);
  EXPECT_EQ(frames_in_bridge, 0u);
}

// Host stamps of samples that arrived in bursts (a recording over a loaded link: ten F/T samples
// 2 us apart every 10 ms, poses in pairs): the bridges are still sampled at the streams' rates,
// 1 kHz and 100 Hz, not at the burst spacing (which put 3.9 M wrench samples into the bridges of
// a 10-minute recording).
TEST(ScanTrim, BridgesOfABurstyRecordingAreSampledAtTheStreamsRates) {
  auto s = synthetic_scan(false);
  for (std::size_t i = 0; i < s.wrench->size(); ++i) s.wrench->t[i] = 0.01 * static_cast<double>(i / 10) + 2e-6 * static_cast<double>(i % 10);
  for (std::size_t i = 0; i < s.probe_pose->size(); ++i)
    s.probe_pose->t[i] = 0.02 * static_cast<double>(i / 2) + 1e-5 * static_cast<double>(i % 2);
  const auto r = scan::trim_scan(s, {}, scan::TrimOptions{}, "bursty.h5");
  ASSERT_FALSE(r.bridges.empty());
  const io::Session& t = r.trimmed;
  const auto& b = r.bridges[0];
  const double b0 = b.trimmed_t_start_s + 0.1, b1 = b0 + 1.0;
  std::size_t wrench_in_bridge = 0, poses_in_bridge = 0;
  for (double ti : t.wrench->t) wrench_in_bridge += ti > b0 && ti < b1;
  for (double ti : t.probe_pose->t) poses_in_bridge += ti > b0 && ti < b1;
  EXPECT_NEAR(static_cast<double>(wrench_in_bridge), 1000.0, 2.0);
  EXPECT_NEAR(static_cast<double>(poses_in_bridge), 100.0, 2.0);
}

TEST(ScanTrim, DissimilarImagesAreNotRedundant) {
  // Same poses, but the images of the way back do not look like the way forward: keep it.
  const auto s = synthetic_scan(true);
  const auto r = scan::trim_scan(s, {}, {}, "synthetic.h5");
  EXPECT_DOUBLE_EQ(removed_time(r, "redundant"), 0.0);
  EXPECT_NEAR(r.scan_time_s, 30.0, 1e-6);
  EXPECT_TRUE(r.bridges.size() == 1u);
}

TEST(ScanTrim, GivenAnnotationsReplaceTheSessions) {
  const auto s = synthetic_scan(false);
  // Only area B is of interest.
  const auto r = scan::trim_scan(s, {{26.0, 36.0, "kidney", "sagittal", ""}}, {}, "synthetic.h5");
  EXPECT_NEAR(r.scan_time_s, 10.0, 1e-6);
  EXPECT_TRUE(r.bridges.empty());
  EXPECT_NEAR(r.trimmed_time_s, 10.0, 1e-6);
}

TEST(ScanTrim, RefusesSessionsItCannotTrim) {
  auto s = synthetic_scan(false);
  s.annotations.clear();
  EXPECT_THROW(scan::trim_scan(s, {}, {}, "x.h5"), InputError);
  s = synthetic_scan(false);
  s.wrench.reset();
  EXPECT_THROW(scan::trim_scan(s, {}, {}, "x.h5"), InputError);
}

TEST(ScanTrim, SmoothedDistanceIgnoresTrackerNoise) {
  // 10 cm in 20 s at 120 Hz with 0.2 mm of tracker noise per axis: the raw sum more than
  // doubles the length, the 0.25 s bin means give the travel.
  io::PoseStream p;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.0002);
  for (int k = 0; k <= 2400; ++k) {
    p.t.push_back(k / 120.0);
    p.position.push_back(Eigen::Vector3d(0.1 * k / 2400.0 + noise(rng), noise(rng), noise(rng)));
    p.orientation.push_back(Eigen::Quaterniond::Identity());
    p.status.push_back(k % 300 < 290 ? 1 : 0);  // dropouts too
  }
  EXPECT_GT(scan::path_length(p), 0.3);
  EXPECT_NEAR(scan::smoothed_path_length(p), 0.1, 0.008);
}

TEST(ScanTrim, BridgesOverThePhantomStayOutOfTheBody) {
  // The synthetic expert's exam (5x fast, no images: the pose test alone decides), trimmed with
  // time constants scaled alike: every bridge's travel through the air stays above the skin,
  // including flank to flank (a straight chord there would cut through the abdomen).
  sim::Phantom phantom;
  sim::ExpertOptions eo;
  eo.time_scale = 0.2;
  const auto exam = sim::simulate_freehand_exam(phantom, eo, nullptr);
  scan::TrimOptions o;
  o.section_s = 0.2;
  o.min_revisit_gap_s = 0.6;
  o.fill_gap_s = 0.6;
  o.lift_duration_s = 0.2;
  o.travel_speed_m_s = 0.25;
  o.travel_turn_rate_rad_s = 2.5;
  const auto r = scan::trim_scan(exam.session, {}, o, "exam");
  ASSERT_GE(r.bridges.size(), 5u);
  const auto& p = *r.trimmed.probe_pose;
  double min_clearance = 1e9;
  std::size_t checked = 0;
  for (const auto& b : r.bridges) {
    double b_end = r.trimmed_time_s;
    for (const auto& k : r.kept)
      if (k.trimmed_t_start_s > b.trimmed_t_start_s) b_end = std::min(b_end, k.trimmed_t_start_s);
    for (std::size_t i = 0; i < p.size(); ++i) {
      if (p.t[i] < b.trimmed_t_start_s + o.lift_duration_s || p.t[i] > b_end - o.lift_duration_s) continue;
      min_clearance = std::min(min_clearance, -phantom.depth_below_skin(p.position[i]));
      ASSERT_FALSE(phantom.inside_body(p.position[i])) << "bridge at " << p.t[i] << " (" << b.trimmed_t_start_s << " - "
                                                       << b_end << ") " << p.position[i].transpose() << " depth "
                                                       << phantom.depth_below_skin(p.position[i]);
      ++checked;
    }
  }
  EXPECT_GT(checked, 100u);
  // Air under the face centre all the way (first-order distance; smallest near the steep flanks,
  // where the approach to a kidney starts beside the body).
  EXPECT_GT(min_clearance, 0.003);
  for (const auto& c : r.coverage) EXPECT_GE(c.covered_fraction, 0.95) << c.organ;
}
