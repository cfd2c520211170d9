// The synthetic radiologist: a valid session whose forces have the paper's structure.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "force/pod_series.h"
#include "io/session.h"
#include "sim/expert.h"
#include "sim/phantom.h"

using namespace robus;

namespace {
const sim::ExamResult& short_exam() {
  static const sim::ExamResult exam = [] {
    sim::Phantom ph;
    sim::ExpertOptions o;
    o.time_scale = 0.2;  // about 70 s
    return sim::simulate_freehand_exam(ph, o, nullptr);
  }();
  return exam;
}
}  // namespace

TEST(Expert, SessionIsValidWithStreamsAtTheirRates) {
  const auto& e = short_exam();
  const auto& s = e.session;
  EXPECT_EQ(io::validate(s), "");
  ASSERT_TRUE(s.wrench && s.probe_pose);
  EXPECT_FALSE(s.ultrasound.has_value());
  const double dur = s.wrench->t.back();
  EXPECT_NEAR(dur, e.duration_s, 0.002);
  EXPECT_NEAR(s.wrench->size() / dur, 1000.0, 1.0);
  EXPECT_NEAR(s.probe_pose->size() / dur, 120.0, 0.5);
  std::size_t dropouts = 0;
  for (auto st : s.probe_pose->status) dropouts += st == 0;
  EXPECT_GT(dropouts, 0u);
  EXPECT_LT(dropouts, s.probe_pose->size() / 20);
  // Seven visits of areas of interest, each annotated with organ and plane.
  ASSERT_EQ(s.annotations.size(), 7u);
  EXPECT_EQ(s.annotations[0].organ, "liver");
  EXPECT_EQ(s.annotations[1].plane, "transverse");
  EXPECT_EQ(s.annotations.back().organ, "gallbladder");  // the redundant re-check
}

TEST(Expert, PushesFiveToTwentyNewtonsAlongTheSkinNormal) {
  const auto& e = short_exam();
  const auto& s = e.session;
  sim::Phantom ph;
  std::size_t in_range = 0, annotated = 0;
  double angle_sum = 0.0;
  std::size_t pose_i = 0;
  for (std::size_t i = 0; i < s.wrench->size(); i += 10) {
    const double t = s.wrench->t[i];
    bool in_area = false;
    for (const auto& a : s.annotations) in_area |= t >= a.t_start + 0.5 && t <= a.t_end - 0.5;
    if (!in_area) continue;
    ++annotated;
    const double f = s.wrench->force[i].norm();
    in_range += f >= 5.0 && f <= 20.0;
    while (pose_i + 1 < s.probe_pose->size() && s.probe_pose->t[pose_i + 1] <= t) ++pose_i;
    if (!s.probe_pose->status[pose_i]) continue;
    const auto& p = s.probe_pose->position[pose_i];
    const Eigen::Vector3d n = ph.skin_normal(p.x(), p.z());
    angle_sum += std::acos(std::clamp(-s.wrench->force[i].normalized().dot(n), -1.0, 1.0));
  }
  const double frac = static_cast<double>(in_range) / annotated;
  const double mean_angle = angle_sum / annotated * 180.0 / 3.14159265358979;
  std::printf("expert: %.1f %% of annotated samples in 5-20 N, mean angle force vs skin normal %.2f deg\n",
              100 * frac, mean_angle);
  EXPECT_GT(frac, 0.95);
  // Not exactly along the normal: sliding drags the skin (the tangential plough force).
  EXPECT_LT(mean_angle, 15.0);
}

TEST(Expert, ForceIsControlledAlongOneDirection) {
  const auto& s = short_exam().session;
  force::ForceSeries fs{s.wrench->t, s.wrench->force, "phantom"};
  const auto pod = force::extract_pod(fs, {100});
  const auto sum = force::summarize(pod);
  const auto sig = sum["sigma_mean_N"];
  std::printf("expert POD: mean sigma %.3f %.4f %.4f N\n", sig[0].get<double>(), sig[1].get<double>(),
              sig[2].get<double>());
  EXPECT_GT(sig[0].get<double>(), 7.0);
  EXPECT_LT(sig[1].get<double>(), 0.5);
  EXPECT_LT(sig[2].get<double>(), sig[1].get<double>());
  EXPECT_GT(sig[0].get<double>() / sig[1].get<double>(), 20.0);
}

TEST(Expert, SameSeedSameExam) {
  sim::Phantom ph;
  sim::ExpertOptions o;
  o.time_scale = 0.02;
  const auto a = sim::simulate_freehand_exam(ph, o, nullptr);
  const auto b = sim::simulate_freehand_exam(ph, o, nullptr);
  EXPECT_EQ(a.session.wrench->force, b.session.wrench->force);
  EXPECT_EQ(a.session.probe_pose->status, b.session.probe_pose->status);
  o.ft.seed = 99;
  const auto c = sim::simulate_freehand_exam(ph, o, nullptr);
  EXPECT_NE(a.session.wrench->force, c.session.wrench->force);
}
