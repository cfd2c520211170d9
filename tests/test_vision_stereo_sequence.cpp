// Stereo sequences: index patterns, the pairs of image lists and videos with their refusals, and the
// fusion of a static scene's frames against the phantom's true skin (lower error than one pair).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "core/errors.h"
#include "io/point_cloud.h"
#include "sim/phantom.h"
#include "sim/stereo_camera.h"
#include "test_support.h"
#include "vision/stereo_fusion.h"
#include "vision/stereo_matching.h"
#include "vision/stereo_sequence.h"

namespace robus::vision {
namespace {

namespace fs = std::filesystem;

TEST(VisionStereoSequence, IndexPatterns) {
  EXPECT_TRUE(is_index_pattern("cloud_%03d.pcd"));
  EXPECT_TRUE(is_index_pattern("/a/%d.png"));
  EXPECT_FALSE(is_index_pattern("cloud.pcd"));
  EXPECT_FALSE(is_index_pattern("100%%.pcd"));
  EXPECT_FALSE(is_index_pattern("%d_%d.pcd"));
  EXPECT_FALSE(is_index_pattern("%s.pcd"));
  EXPECT_EQ(format_index("cloud_%03d.pcd", 7), "cloud_007.pcd");
  EXPECT_EQ(format_index("cloud_%03d.pcd", 1234), "cloud_1234.pcd");
  EXPECT_EQ(format_index("f%d", 12), "f12");
  EXPECT_EQ(format_index("100%%_%2d.png", 3), "100%_ 3.png");
  EXPECT_THROW(format_index("cloud.pcd", 1), UsageError);
  EXPECT_TRUE(is_video_path("x/rig.AVI"));
  EXPECT_FALSE(is_video_path("x/rig.png"));
}

// A smooth random texture (what a codec keeps well), different for each seed.
cv::Mat texture(int w, int h, int seed) {
  cv::Mat m(h, w, CV_8UC3);
  cv::theRNG().state = static_cast<std::uint64_t>(seed) + 1;
  cv::randu(m, cv::Scalar::all(0), cv::Scalar::all(255));
  cv::GaussianBlur(m, m, cv::Size(7, 7), 2.0);
  cv::normalize(m, m, 0, 255, cv::NORM_MINMAX);
  return m;
}

TEST(VisionStereoSequence, ListsAndPatternsPairUpAndBadFramesAreNamed) {
  const fs::path dir = test::scratch_dir("vision_stereo_sequence") / "files";
  fs::create_directories(dir);
  const cv::Size size(64, 48);
  for (int i = 1; i <= 3; ++i) {
    cv::imwrite((dir / ("L_" + std::to_string(i) + ".png")).string(), texture(64, 48, i));
    cv::imwrite((dir / ("R_" + std::to_string(i) + ".png")).string(), texture(64, 48, i));
  }
  StereoSequenceSpec spec;
  spec.left = {(dir / "L_%d.png").string()};
  spec.right = {(dir / "R_%d.png").string()};
  spec.first = 1;
  auto seq = open_stereo_sequence(spec, size);
  ASSERT_EQ(seq->size(), 3u);
  EXPECT_EQ(seq->name(2), (dir / "L_3.png").string() + " / " + (dir / "R_3.png").string());
  cv::Mat l, r;
  seq->read(1, l, r);
  EXPECT_EQ(l.size(), size);
  // From index 0 the pattern finds nothing: the first missing file is named.
  spec.first = 0;
  try {
    open_stereo_sequence(spec, size);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), (dir / "L_0.png").string());
  }
  // Counts that do not pair up; a frame of another size (named, against the first frame's); an
  // unreadable file.
  StereoSequenceSpec bad;
  bad.left = {(dir / "L_1.png").string(), (dir / "L_2.png").string()};
  bad.right = {(dir / "R_1.png").string()};
  EXPECT_THROW(open_stereo_sequence(bad, size), UsageError);
  cv::imwrite((dir / "small.png").string(), texture(32, 48, 0));
  bad.right = {(dir / "R_1.png").string(), (dir / "small.png").string()};
  try {
    open_stereo_sequence(bad, size);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), (dir / "small.png").string());
    EXPECT_NE(e.problem().find("the sequence's first frame is 64x48"), std::string::npos) << e.what();
  }
  test::write_file(dir, "text.png", "not an image");
  bad.right = {(dir / "R_1.png").string(), (dir / "text.png").string()};
  try {
    open_stereo_sequence(bad, size);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), (dir / "text.png").string());
  }
}

std::string write_video(const fs::path& path, const std::vector<cv::Mat>& frames) {
  cv::VideoWriter w(path.string(), cv::CAP_OPENCV_MJPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0,
                    frames.front().size());
  EXPECT_TRUE(w.isOpened());
  for (const auto& f : frames) w.write(f);
  w.release();
  return path.string();
}

TEST(VisionStereoSequence, SideBySideAndTwoFileVideos) {
  const fs::path dir = test::scratch_dir("vision_stereo_sequence") / "video";
  fs::create_directories(dir);
  std::vector<cv::Mat> sbs, left, right;
  for (int i = 0; i < 4; ++i) {
    cv::Mat l = texture(64, 48, i), r = texture(64, 48, i + 10), both;
    cv::hconcat(l, r, both);
    sbs.push_back(both);
    left.push_back(l);
    right.push_back(r);
  }
  StereoSequenceSpec spec;
  spec.side_by_side = write_video(dir / "sbs.avi", sbs);
  auto seq = open_stereo_sequence(spec, cv::Size(64, 48));
  ASSERT_EQ(seq->size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    cv::Mat l, r;
    seq->read(i, l, r);
    ASSERT_EQ(l.size(), cv::Size(64, 48));
    ASSERT_EQ(r.size(), cv::Size(64, 48));
    // MJPG is lossy: the halves are the frames' to within the codec's error.
    const double to_left = cv::norm(l, left[i], cv::NORM_L1) / l.total() / 3;
    const double to_right = cv::norm(l, right[i], cv::NORM_L1) / l.total() / 3;
    EXPECT_LT(to_left, 8.0) << i;
    EXPECT_GT(to_right, 3 * to_left) << i;
    EXPECT_LT(cv::norm(r, right[i], cv::NORM_L1) / r.total() / 3, 8.0) << i;
  }
  EXPECT_EQ(seq->name(3), spec.side_by_side + " frame 3");
  StereoSequenceSpec two;
  two.left = {write_video(dir / "left.avi", left)};
  two.right = {write_video(dir / "right.avi", right)};
  EXPECT_EQ(open_stereo_sequence(two, cv::Size(64, 48))->size(), 4u);
  right.pop_back();
  two.right = {write_video(dir / "right3.avi", right)};
  try {
    open_stereo_sequence(two, cv::Size(64, 48));
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), two.right[0]);
    EXPECT_NE(e.problem().find("3 frames, the left video"), std::string::npos) << e.what();
  }
  // The side-by-side video against a calibration of another size.
  EXPECT_THROW(open_stereo_sequence(spec, cv::Size(128, 48)), InputError);
}

// stereo-cloud on a side-by-side MJPG video of a textured plane at disparity 40 px (f = 500 px,
// B = 0.12 m: Z = 1.5 m): one cloud per frame under the output pattern, and one fused.
TEST(VisionStereoSequence, TheToolReadsASideBySideVideo) {
  const fs::path dir = test::scratch_dir("vision_stereo_sequence") / "tool";
  fs::create_directories(dir);
  const int w = 400, h = 300, d = 40;
  std::vector<cv::Mat> frames;
  const cv::Mat wide = texture(w + d, h, 5);
  for (int i = 0; i < 3; ++i) {
    cv::Mat noise(h, w + d, CV_8UC3), f, both;
    cv::randn(noise, cv::Scalar::all(0), cv::Scalar::all(3));
    cv::add(wide, noise, f);
    cv::hconcat(f(cv::Rect(0, 0, w, h)), f(cv::Rect(d, 0, w, h)), both);
    frames.push_back(both);
  }
  const std::string video = write_video(dir / "rig.avi", frames);
  const std::string calib = test::write_file(dir, "ideal.yaml",
      "%YAML:1.0\n---\nimage_width: 400\nimage_height: 300\n"
      "K1: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 200., 0., 500., 150., 0., 0., 1. ]\n"
      "D1: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n"
      "K2: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 500., 0., 200., 0., 500., 150., 0., 0., 1. ]\n"
      "D2: !!opencv-matrix\n   rows: 1\n   cols: 5\n   dt: d\n   data: [ 0., 0., 0., 0., 0. ]\n"
      "R: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n   data: [ 1., 0., 0., 0., 1., 0., 0., 0., 1. ]\n"
      "T: !!opencv-matrix\n   rows: 3\n   cols: 1\n   dt: d\n   data: [ -0.12, 0., 0. ]\n");
  const std::string bin = std::string(ROBUS_BIN_DIR) + "/stereo-cloud";
  const std::string common = " --side-by-side '" + video + "' --calibration '" + calib + "' --num-disparities 64 -q ";
  ASSERT_EQ(std::system((bin + common + "-o '" + (dir / "c_%d.pcd").string() + "'").c_str()), 0);
  ASSERT_EQ(std::system((bin + common + "--fuse -o '" + (dir / "fused.pcd").string() + "'").c_str()), 0);
  for (const char* name : {"c_0.pcd", "c_1.pcd", "c_2.pcd", "fused.pcd"}) {
    const auto pc = io::read_point_cloud((dir / name).string());
    std::vector<float> z;
    for (const auto& p : pc.points)
      if (std::isfinite(p.z())) z.push_back(p.z());
    ASSERT_GT(z.size(), 50000u) << name;
    std::nth_element(z.begin(), z.begin() + z.size() / 2, z.end());
    EXPECT_NEAR(z[z.size() / 2], 1.5, 0.01) << name;
  }
  EXPECT_FALSE(fs::exists(dir / "c_3.pcd"));
}

// The rig's own truth as its calibration (exact intrinsics, distortion and baseline).
StereoCalibration rig_calibration(const sim::StereoImages& rig, int w, int h) {
  StereoCalibration c;
  c.image_size = cv::Size(w, h);
  cv::Mat K(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k) K.at<double>(r, k) = rig.K(r, k);
  c.left.K = K;
  c.left.D = (cv::Mat_<double>(1, 5) << rig.k1, rig.k2, 0, 0, 0);
  c.right = c.left;
  c.R = cv::Mat::eye(3, 3, CV_64F);
  c.T = (cv::Mat_<double>(3, 1) << -rig.baseline_m, 0, 0);
  rectify(c);
  return c;
}

// The median and 95th percentile of |range difference| between two organized clouds over the
// pixels both have (m).
std::pair<double, double> range_difference(const StereoCloud& a, const StereoCloud& b) {
  std::vector<double> d;
  for (std::size_t i = 0; i < a.points.size(); ++i)
    if (std::isfinite(a.points[i].z()) && std::isfinite(b.points[i].z()))
      d.push_back(std::abs(a.points[i].norm() - b.points[i].norm()));
  std::sort(d.begin(), d.end());
  return {d[d.size() / 2], d[d.size() * 95 / 100]};
}

TEST(VisionStereoFusion, FusedFramesAreCloserToTheTrueSkinAndRepeatBetter) {
  const sim::Phantom phantom;
  sim::StereoCameraOptions co;
  co.baseline_m = 0.06;
  sim::StereoImageOptions so;
  so.pixel_noise = 4.0;  // a noisier camera than the default, so that the frames' noise shows
  StereoMatchOptions mo;
  StereoFusion first3, second3;
  StereoCalibration cal;
  Eigen::Isometry3d left_to_phantom;
  std::vector<StereoCloud> singles;
  for (std::uint64_t k = 1; k <= 6; ++k) {
    so.noise_seed = k;
    const auto rig = sim::render_stereo_images(phantom, co, so);
    if (k == 1) {
      cal = rig_calibration(rig, co.width, co.height);
      left_to_phantom = rig.left_to_phantom;
    }
    StereoCloud c = compute_stereo_cloud(rig.left, rig.right, cal, mo);
    (k <= 3 ? first3 : second3).add(c);
    if (k <= 2) singles.push_back(std::move(c));
  }
  StereoFusionStats st;
  const StereoCloud a = first3.fuse(cal, mo, &st), b = second3.fuse(cal, mo);
  EXPECT_EQ(st.frames, 3u);
  EXPECT_EQ(a.width, co.width);
  EXPECT_EQ(a.points.size(), static_cast<std::size_t>(co.width) * co.height);
  EXPECT_EQ(st.fused + st.too_few + st.spread, a.points.size());
  const auto single = sim::stereo_cloud_error(phantom, dense_cloud(singles[0]), left_to_phantom, co);
  const auto fused = sim::stereo_cloud_error(phantom, dense_cloud(a), left_to_phantom, co);
  // Against the truth: lower mean and p95 with as many skin points (the rest of the error is the
  // matcher's own, the same in every frame: a fixed scene and texture).
  EXPECT_GT(single.on_skin, 30000u);
  EXPECT_GT(fused.on_skin, single.on_skin * 95 / 100);
  EXPECT_LT(fused.mean_abs_m, 0.98 * single.mean_abs_m);
  EXPECT_LT(fused.p95_abs_m, 0.95 * single.p95_abs_m);
  // Repeatability, the frames' noise alone: two fused clouds of three frames each differ much
  // less than two single frames do.
  const auto rep_single = range_difference(singles[0], singles[1]), rep_fused = range_difference(a, b);
  std::printf("single: %zu on skin, mean %.3f mm, p95 %.3f mm, repeat median %.3f p95 %.3f mm; "
              "fused 3: %zu, %.3f, %.3f, %.3f, %.3f mm\n",
              single.on_skin, 1e3 * single.mean_abs_m, 1e3 * single.p95_abs_m, 1e3 * rep_single.first,
              1e3 * rep_single.second, fused.on_skin, 1e3 * fused.mean_abs_m, 1e3 * fused.p95_abs_m,
              1e3 * rep_fused.first, 1e3 * rep_fused.second);
  EXPECT_LT(rep_fused.first, 0.75 * rep_single.first);
  EXPECT_LT(rep_fused.second, 0.75 * rep_single.second);
  // The same texture and scene under new noise: the frames differ by about the noise.
  so.noise_seed = 1;
  const auto f1 = sim::render_stereo_images(phantom, co, so);
  so.noise_seed = 2;
  const auto f2 = sim::render_stereo_images(phantom, co, so);
  const double diff = cv::norm(f1.left, f2.left, cv::NORM_L1) / f1.left.total() / 3;
  EXPECT_GT(diff, 1.0);
  EXPECT_LT(diff, 2.5 * so.pixel_noise);
}

TEST(VisionStereoFusion, PixelsMatchedInTooFewFramesOrDisagreeingAreDropped) {
  const int w = 4, h = 1;
  StereoCalibration cal;
  cal.image_size = cv::Size(w, h);
  cal.left.K = (cv::Mat_<double>(3, 3) << 100, 0, 2, 0, 100, 0.5, 0, 0, 1);
  cal.left.D = cv::Mat::zeros(1, 5, CV_64F);
  cal.right = cal.left;
  cal.R = cv::Mat::eye(3, 3, CV_64F);
  cal.T = (cv::Mat_<double>(3, 1) << -0.1, 0, 0);
  rectify(cal);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  // Pixel 0: 10, 10.25, 30 -> median 10.25; pixel 1: one frame of three; pixel 2: 5, 9, 13 (spread 4);
  // pixel 3: none.
  const float d[3][4] = {{10.0f, 8.0f, 5.0f, nan}, {10.25f, nan, 9.0f, nan}, {30.0f, nan, 13.0f, nan}};
  StereoFusion fusion;
  for (const auto& row : d) {
    StereoCloud c;
    c.width = w;
    c.height = h;
    c.disparity = cv::Mat(h, w, CV_32F);
    for (int x = 0; x < w; ++x) c.disparity.at<float>(0, x) = row[x];
    c.colors.assign(4, {30, 60, 90});
    fusion.add(c);
  }
  StereoFusionStats st;
  StereoMatchOptions mo;
  const StereoCloud f = fusion.fuse(cal, mo, &st);
  EXPECT_EQ(st.fused, 1u);
  EXPECT_EQ(st.too_few, 2u);
  EXPECT_EQ(st.spread, 1u);
  // The median 10.25, the mean of the disparities within 0.25 px of it (10 and 10.25) fused.
  EXPECT_FLOAT_EQ(f.disparity.at<float>(0, 0), 10.125f);
  EXPECT_NEAR(f.points[0].z(), cal.P1.at<double>(0, 0) * 0.1 / 10.125, 1e-3);  // Z = f B / d
  EXPECT_TRUE(std::isnan(f.points[1].z()));
  EXPECT_EQ(f.colors[3][2], 90);
  StereoFusionOptions median_only;
  median_only.inlier_px = 0.0;
  StereoFusion by_median(median_only);
  for (const auto& row : d) {
    StereoCloud c;
    c.width = w;
    c.height = h;
    c.disparity = cv::Mat(h, w, CV_32F);
    for (int x = 0; x < w; ++x) c.disparity.at<float>(0, x) = row[x];
    c.colors.assign(4, {30, 60, 90});
    by_median.add(c);
  }
  EXPECT_FLOAT_EQ(by_median.fuse(cal, mo).disparity.at<float>(0, 0), 10.25f);
  StereoCloud other;
  other.width = 2;
  other.height = 1;
  other.disparity = cv::Mat(1, 2, CV_32F, cv::Scalar(1.0f));
  other.colors.assign(2, {0, 0, 0});
  EXPECT_THROW(fusion.add(other), std::invalid_argument);
}

}  // namespace
}  // namespace robus::vision
