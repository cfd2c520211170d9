// Pose interpolation (sync-frames) on PLUS's TransformInterpolationTest recording and on
// generated streams: exact at samples, smooth between them, refusals where PLUS refuses.
#include <gtest/gtest.h>

#include <cmath>

#include "volume/frame_sync.h"
#include "volume/pose_interpolation.h"
#include "volume/tracked_frames.h"

using namespace robus::volume;

namespace {
const std::string kPlus = std::string(ROBUS_EXAMPLES_DIR) + "/plus/";

double angle_deg(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b) * 180.0 / M_PI;
}
}  // namespace

// Figure 2 of issue 7.
TEST(VolumePoseInterpolation, TransformInterpolationTestRecording) {
  const TrackedFrames f = read_plus_sequence(kPlus + "TransformInterpolationTest.igs.mha");
  ASSERT_EQ(f.size(), 500u);
  const auto& probe = f.transforms.at("ProbeToTracker");
  const PoseSamples s = pose_samples_from_matrices(f.t, probe.matrix, probe.valid);
  // 1) At the sample times the interpolated pose is the recorded one.
  std::size_t at_samples = 0;
  for (std::size_t i = 0; i < f.size(); ++i) {
    const auto p = interpolate_pose(s, f.t[i]);
    if (!probe.valid[i]) continue;
    // Repeated timestamps resolve to the last sample of the run; compare against it.
    ASSERT_EQ(p.status, PoseStatus::kOk);
    const Eigen::Matrix4d m = interpolate_matrix(probe.matrix, s, p);
    EXPECT_EQ(m, probe.matrix[p.before]);
    EXPECT_EQ(f.t[p.before], f.t[i]);
    ++at_samples;
  }
  EXPECT_GT(at_samples, 400u);
  // 2) Queried at five times the tracker's rate over the whole recording (the step of PLUS's
  // own TransformInterpolationTest), the pose moves at most 0.5 mm and 1 degree from one query
  // to the next.
  const double rate = (f.size() - 1) / (f.t.back() - f.t.front());
  const double step = 1.0 / (5.0 * rate);
  double max_mm = 0, max_deg = 0;
  std::size_t queries = 0;
  InterpolatedPose prev;
  bool have_prev = false;
  for (double t = f.t.front(); t <= f.t.back(); t += step) {
    const auto p = interpolate_pose(s, t);
    if (p.status != PoseStatus::kOk) { have_prev = false; continue; }
    if (have_prev) {
      max_mm = std::max(max_mm, (p.position - prev.position).norm());
      max_deg = std::max(max_deg, angle_deg(p.orientation, prev.orientation));
    }
    prev = p;
    have_prev = true;
    ++queries;
  }
  std::printf("TransformInterpolationTest: %zu samples (%.1f Hz), %zu exact at sample times, %zu queries every %.2f ms: max step %.4f mm, %.4f deg\n",
              f.size(), rate, at_samples, queries, step * 1000, max_mm, max_deg);
  EXPECT_GT(queries, 500u);
  EXPECT_LE(max_mm, 0.5);
  EXPECT_LE(max_deg, 1.0);
}

TEST(VolumePoseInterpolation, LinearTranslationAndShortestArcSlerp) {
  PoseSamples s;
  s.t = {0.0, 1.0};
  s.position = {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(10, -4, 2)};
  const Eigen::Quaterniond q0(Eigen::AngleAxisd(0.0, Eigen::Vector3d::UnitZ()));
  Eigen::Quaterniond q1(Eigen::AngleAxisd(0.6, Eigen::Vector3d::UnitZ()));
  q1.coeffs() = -q1.coeffs();  // same rotation, opposite hemisphere: must still take the short way
  s.orientation = {q0, q1};
  s.valid = {1, 1};
  const auto p = interpolate_pose(s, 0.25, PoseInterpolationOptions{2.0});
  ASSERT_EQ(p.status, PoseStatus::kOk);
  EXPECT_NEAR((p.position - Eigen::Vector3d(2.5, -1, 0.5)).norm(), 0, 1e-12);
  EXPECT_NEAR(angle_deg(p.orientation, q0), 0.15 * 180 / M_PI, 1e-9);
}

TEST(VolumePoseInterpolation, RefusesGapsInvalidNeighboursAndExtrapolation) {
  PoseSamples s;
  s.t = {0.0, 0.1, 0.2, 1.0, 1.1, 1.2};
  for (std::size_t i = 0; i < s.t.size(); ++i) {
    s.position.emplace_back(double(i), 0, 0);
    s.orientation.push_back(Eigen::Quaterniond::Identity());
  }
  s.valid = {1, 1, 1, 1, 0, 1};
  EXPECT_EQ(interpolate_pose(s, 0.15).status, PoseStatus::kOk);
  EXPECT_EQ(interpolate_pose(s, 0.6).status, PoseStatus::kOk);  // 0.4 s from both: within 0.5 s
  PoseInterpolationOptions tight{0.3};
  EXPECT_EQ(interpolate_pose(s, 0.6, tight).status, PoseStatus::kGap);
  EXPECT_EQ(interpolate_pose(s, 0.25).status, PoseStatus::kGap);   // 0.75 s to the next sample
  EXPECT_EQ(interpolate_pose(s, 1.05).status, PoseStatus::kInvalidNeighbour);
  EXPECT_EQ(interpolate_pose(s, -0.01).status, PoseStatus::kOutOfRange);
  EXPECT_EQ(interpolate_pose(s, 1.21).status, PoseStatus::kOutOfRange);
}

TEST(VolumePoseInterpolation, SyncSequenceWithZeroOffsetKeepsRecordedPoses) {
  const TrackedFrames f = read_plus_sequence(kPlus + "NwirePhantomFreehand.igs.mha");
  const auto r = sync_sequence(f, {});
  EXPECT_EQ(r.frames_total, 97u);
  EXPECT_EQ(r.frames_valid, 97u);
  for (std::size_t i = 0; i < f.size(); ++i)
    EXPECT_EQ(r.frames.transforms.at("ProbeToTracker").matrix[i], f.transforms.at("ProbeToTracker").matrix[i]);
  // An offset larger than the recording leaves no frame with a pose.
  FrameSyncOptions late;
  late.time_offset_s = 100;
  EXPECT_EQ(sync_sequence(f, late).frames_valid, 0u);
}

// sync-frames and the reader of synchronised sessions build their tracked frames with one helper:
// a session whose poses already sit at the image times gives the same frames either way.
TEST(VolumePoseInterpolation, SessionConversionsAgreeOnSynchronisedSession) {
  robus::io::UltrasoundStream us;
  us.width = 3;
  us.height = 2;
  us.spacing_x_m = 0.0002;
  us.spacing_y_m = 0.0003;
  us.image_to_probe.col(3).head<3>() = Eigen::Vector3d(0.01, -0.02, 0.0);
  robus::io::PoseStream pp;
  for (int i = 0; i < 4; ++i) {
    us.t.push_back(0.1 * i);
    for (int k = 0; k < us.width * us.height; ++k) us.pixels.push_back(static_cast<std::uint8_t>(10 * i + k));
    pp.t.push_back(0.1 * i);
    pp.position.emplace_back(0.001 * i, 0.05, -0.002 * i);
    pp.orientation.emplace_back(Eigen::AngleAxisd(0.2 * i, Eigen::Vector3d(0, 0.6, 0.8)));
    pp.status.push_back(i == 2 ? 0 : 1);
  }
  robus::io::Session s;
  s.ultrasound = us;
  s.probe_pose = pp;

  const TrackedFrames read = tracked_frames_from_session(s, "synced.h5");
  const FrameSyncResult synced = sync_session(s, "synced.h5", {});
  const TrackedFrames& f = synced.frames;
  ASSERT_EQ(read.transforms.size(), 1u);
  ASSERT_EQ(f.transforms.size(), 1u);
  ASSERT_EQ(read.transforms.count("ProbeToPhantom"), 1u);
  ASSERT_EQ(f.transforms.count("ProbeToPhantom"), 1u);
  EXPECT_EQ(f.source, read.source);
  EXPECT_EQ(f.width, 3);
  EXPECT_EQ(f.height, 2);
  EXPECT_EQ(f.pixels, us.pixels);
  EXPECT_EQ(f.pixels, read.pixels);
  EXPECT_EQ(f.t, read.t);
  EXPECT_EQ(f.image_valid, std::vector<std::uint8_t>(4, 1));
  EXPECT_EQ(f.static_transforms.at("ImageToProbe"), read.static_transforms.at("ImageToProbe"));
  // Pixel (1, 0) is 0.2 mm along the image's x axis from the calibration's origin (10, -20, 0) mm.
  const Eigen::Vector4d p = f.static_transforms.at("ImageToProbe") * Eigen::Vector4d(1, 0, 0, 1);
  EXPECT_NEAR((p.head<3>() - Eigen::Vector3d(10.2, -20, 0)).norm(), 0, 1e-12);
  const auto& a = read.transforms.at("ProbeToPhantom");
  const auto& b = f.transforms.at("ProbeToPhantom");
  ASSERT_EQ(a.matrix.size(), 4u);
  ASSERT_EQ(b.matrix.size(), 4u);
  EXPECT_EQ(a.valid, (std::vector<std::uint8_t>{1, 1, 0, 1}));
  EXPECT_TRUE(b.valid[0]);
  EXPECT_FALSE(b.valid[2]);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(a.matrix[i](0, 3), 1.0 * static_cast<double>(i), 1e-12);  // mm
    // sync-frames may also refuse a pose next to an invalid one; where both have one, it agrees.
    if (!a.valid[i] || !b.valid[i]) continue;
    EXPECT_NEAR((a.matrix[i] - b.matrix[i]).norm(), 0, 1e-9) << i;
  }
}
