// Stereo calibration on OpenCV's public sample set (tests/data/stereo) and stereo matching on
// synthetic rectified pairs of known disparity.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <filesystem>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "io/json_schema.h"
#include "io/point_cloud.h"
#include "test_support.h"
#include "vision/stereo_calibration.h"
#include "vision/stereo_matching.h"

namespace robus::vision {
namespace {

const std::string kStereoDir = std::string(ROBUS_TEST_DATA_DIR) + "/stereo";

void sample_pairs(std::vector<std::string>& left, std::vector<std::string>& right) {
  for (int i : {1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 12, 13, 14}) {
    char l[32], r[32];
    std::snprintf(l, sizeof l, "/left%02d.jpg", i);
    std::snprintf(r, sizeof r, "/right%02d.jpg", i);
    left.push_back(kStereoDir + l);
    right.push_back(kStereoDir + r);
  }
}

StereoCalibrationOptions sample_options() {
  StereoCalibrationOptions o;
  o.board.cols = 9;
  o.board.rows = 6;
  o.board.square_m = 0.025;
  return o;
}

const StereoCalibration& sample_calibration() {
  static const StereoCalibration c = [] {
    std::vector<std::string> l, r;
    sample_pairs(l, r);
    return calibrate_stereo(l, r, sample_options());
  }();
  return c;
}

TEST(VisionStereoCalibration, OpenCVSampleSetCalibratesBelowSixTenthsOfAPixel) {
  const auto& c = sample_calibration();
  EXPECT_EQ(c.pairs_used(), 13);
  EXPECT_LT(c.rms_reprojection_px, 0.6);
  EXPECT_GT(c.rms_reprojection_px, 0.2);  // a perfect fit of real images would be suspicious
  // The cameras sit side by side, about 3.3 squares apart along x (the left camera's -x in T).
  EXPECT_GT(c.baseline_m() / c.board.square_m, 3.0);
  EXPECT_LT(c.baseline_m() / c.board.square_m, 3.7);
  EXPECT_LT(c.T.at<double>(0), 0.0);
  EXPECT_GT(std::abs(c.T.at<double>(0)), 0.95 * c.baseline_m());
  // Both focal lengths are near OpenCV's own saved value for the left camera (about 535 px).
  EXPECT_NEAR(c.left.K.at<double>(0, 0), 535.0, 15.0);
  EXPECT_NEAR(c.right.K.at<double>(0, 0), 535.0, 15.0);
  for (const auto& p : c.pairs) {
    EXPECT_TRUE(p.used) << p.left;
    EXPECT_EQ(p.corners, 54);
    EXPECT_GT(p.rms_left_px, 0.0);
    EXPECT_LT(p.rms_left_px, 2.0);
  }
  // Rectified: the same rows in both images (P2's only translation is the baseline along x).
  EXPECT_NEAR(c.P1.at<double>(1, 1), c.P2.at<double>(1, 1), 1e-9);
  EXPECT_NEAR(c.P2.at<double>(1, 3), 0.0, 1e-9);
  EXPECT_LT(c.P2.at<double>(0, 3), 0.0);
}

TEST(VisionStereoCalibration, JsonMatchesItsSchemaAndRoundTrips) {
  const auto& c = sample_calibration();
  nlohmann::json j = to_json(c);
  EXPECT_TRUE(io::schema_errors(j, "stereo-calibration").empty());
  EXPECT_DOUBLE_EQ(j["rms_reprojection_px"].get<double>(), c.rms_reprojection_px);
  EXPECT_DOUBLE_EQ(j["baseline_m"].get<double>(), c.baseline_m());
  auto broken = j;
  broken.erase("baseline_m");
  EXPECT_FALSE(io::schema_errors(broken, "stereo-calibration").empty());
  broken = j;
  broken["R"][1] = {1.0, 2.0};
  EXPECT_FALSE(io::schema_errors(broken, "stereo-calibration").empty());

  const auto dir = test::scratch_dir("vision_stereo");
  const auto json_path = test::write_file(dir, "calib.json", j.dump());
  const auto back = read_stereo_calibration(json_path);
  EXPECT_LT(cv::norm(back.left.K, c.left.K, cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(back.Q, c.Q, cv::NORM_INF), 1e-9);
  // OpenCV's FileStorage YAML: the same calibration read back (with OpenCV's own reader too).
  const auto yaml_path = (dir / "calib.yaml").string();
  write_opencv_yaml(yaml_path, c, true);
  const auto from_yaml = read_stereo_calibration(yaml_path);
  EXPECT_LT(cv::norm(from_yaml.right.D, c.right.D, cv::NORM_INF), 1e-12);
  EXPECT_LT(cv::norm(from_yaml.T, c.T, cv::NORM_INF), 1e-12);
  cv::FileStorage fs(yaml_path, cv::FileStorage::READ);
  cv::Mat P2;
  fs["P2"] >> P2;
  EXPECT_LT(cv::norm(P2, c.P2, cv::NORM_INF), 1e-9);
  // A file that is no calibration: InputError naming it.
  const auto bad = test::write_file(dir, "bad.json", R"({"format": "robus-stereo-calibration"})");
  try {
    read_stereo_calibration(bad);
    FAIL() << "accepted a calibration without its fields";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), bad);
  }
}

TEST(VisionStereoCalibration, PairWithoutBoardIsSkippedOrRefusedAndNamed) {
  const auto dir = test::scratch_dir("vision_stereo");
  const std::string blank = (dir / "blank_left.png").string();
  cv::imwrite(blank, cv::Mat(480, 640, CV_8UC1, cv::Scalar(128)));
  std::vector<std::string> l, r;
  sample_pairs(l, r);
  l.resize(6);
  r.resize(6);
  l.push_back(blank);
  r.push_back(r.front());
  auto o = sample_options();
  std::vector<std::string> warnings;
  const auto c = calibrate_stereo(l, r, o, [&](const std::string& w) { warnings.push_back(w); });
  EXPECT_EQ(c.pairs_used(), 6);
  ASSERT_EQ(c.pairs.size(), 7u);
  EXPECT_FALSE(c.pairs.back().used);
  EXPECT_EQ(c.pairs.back().reason, "board not found in the left image");
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("blank_left.png"), std::string::npos);
  EXPECT_TRUE(io::schema_errors(to_json(c), "stereo-calibration").empty());

  o.strict = true;
  try {
    calibrate_stereo(l, r, o);
    FAIL() << "--strict accepted a pair without the board";
  } catch (const InputError& e) {
    EXPECT_EQ(e.path(), blank);
  }
  o.strict = false;
  o.min_pairs = 7;
  try {
    calibrate_stereo(l, r, o);
    FAIL() << "calibrated with fewer pairs than --min-pairs";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("blank_left.png"), std::string::npos) << e.what();
  }
}

// A rig with no distortion and no rotation: f px, baseline B m, principal point at the centre.
StereoCalibration ideal_rig(double f, double baseline, cv::Size size) {
  StereoCalibration c;
  c.image_size = size;
  c.left.K = (cv::Mat_<double>(3, 3) << f, 0, size.width / 2.0, 0, f, size.height / 2.0, 0, 0, 1);
  c.right.K = c.left.K.clone();
  c.left.D = cv::Mat::zeros(1, 5, CV_64F);
  c.right.D = cv::Mat::zeros(1, 5, CV_64F);
  c.R = cv::Mat::eye(3, 3, CV_64F);
  c.T = (cv::Mat_<double>(3, 1) << -baseline, 0, 0);
  rectify(c);
  return c;
}

// A random texture (blurred noise), reproducible.
cv::Mat texture(cv::Size size, int seed) {
  cv::Mat t(size, CV_8UC1);
  cv::RNG rng(static_cast<std::uint64_t>(seed));
  rng.fill(t, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(t, t, cv::Size(3, 3), 0.8);
  return t;
}

TEST(VisionStereoMatching, FrontoParallelPlaneAtKnownDisparityHasItsDepthToAMillimetre) {
  const cv::Size size(320, 240);
  const double f = 400.0, B = 0.1;
  const int d = 48;  // Z = f B / d = 0.8333 m
  const double z_true = f * B / d;
  const auto cal = ideal_rig(f, B, size);
  const cv::Mat wide = texture(cv::Size(size.width + d, size.height), 7);
  // left(x) = wide(x), right(x) = wide(x + d): the left pixel x is seen at x - d in the right image.
  const cv::Mat left = wide(cv::Rect(0, 0, size.width, size.height)).clone();
  cv::Mat right = wide(cv::Rect(d, 0, size.width, size.height)).clone();
  // An occluded patch: independent noise in the right image, no true match for the left pixels there.
  const cv::Rect patch(150, 90, 60, 60);
  texture(patch.size(), 99).copyTo(right(cv::Rect(patch.x - d, patch.y, patch.width, patch.height)));

  StereoMatchOptions o;
  o.num_disparities = 64;
  const auto cloud = compute_stereo_cloud(left, right, cal, o);
  ASSERT_EQ(cloud.width, size.width);
  ASSERT_EQ(cloud.height, size.height);
  ASSERT_EQ(cloud.points.size(), static_cast<std::size_t>(size.area()));
  std::vector<double> err_mm;
  std::size_t in_patch = 0, patch_valid = 0;
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const auto& p = cloud.points[static_cast<std::size_t>(y) * size.width + x];
      const bool inside = patch.contains(cv::Point(x, y));
      if (inside) ++in_patch;
      if (!std::isfinite(p.z())) continue;
      if (inside) {
        ++patch_valid;
        continue;
      }
      err_mm.push_back(1000.0 * std::abs(p.z() - z_true));
      // x, y follow the pinhole model of the left camera.
      EXPECT_NEAR(p.x(), (x - size.width / 2.0) * p.z() / f, 1e-3);
      EXPECT_NEAR(p.y(), (y - size.height / 2.0) * p.z() / f, 1e-3);
    }
  // Matching is impossible in the first d columns (no right pixel) and in the patch.
  const double matchable = static_cast<double>(size.area() - d * size.height - patch.area());
  EXPECT_GT(err_mm.size(), 0.85 * matchable);
  std::sort(err_mm.begin(), err_mm.end());
  const double median = err_mm[err_mm.size() / 2];
  const double p95 = err_mm[err_mm.size() * 95 / 100];
  EXPECT_LT(median, 1.0) << "median depth error " << median << " mm";
  EXPECT_LT(p95, 3.0) << "p95 depth error " << p95 << " mm";
  // The left-right check and the uniqueness test remove most of the occluded patch.
  EXPECT_LT(static_cast<double>(patch_valid), 0.2 * in_patch);
  EXPECT_GT(cloud.left_right + cloud.no_match, static_cast<std::size_t>(0.8 * patch.area()));
  EXPECT_EQ(cloud.valid, err_mm.size() + patch_valid);

}

TEST(VisionStereoMatching, TheBandOccludedByAForegroundSquareHasNoDepthAndBothSurfacesTheirs) {
  // Background at disparity 24, a square in front at disparity 56: the background band just left
  // of the square (56 - 24 = 32 px wide) is seen by the left camera only.
  const cv::Size size(320, 240);
  const int dB = 24, dF = 56, x0 = 160, y0 = 70, w = 90, h = 100;
  const auto cal = ideal_rig(400.0, 0.1, size);
  const cv::Mat B = texture(cv::Size(size.width + 64, size.height), 11), F = texture(cv::Size(w, h), 12);
  cv::Mat left(size, CV_8UC1), right(size, CV_8UC1);
  for (int y = 0; y < size.height; ++y)
    for (int x = 0; x < size.width; ++x) {
      const bool rows = y >= y0 && y < y0 + h;
      left.at<std::uint8_t>(y, x) = rows && x >= x0 && x < x0 + w ? F.at<std::uint8_t>(y - y0, x - x0) : B.at<std::uint8_t>(y, x);
      const int xf = x + dF;  // the right pixel x sees the square where x + dF is on it
      right.at<std::uint8_t>(y, x) = rows && xf >= x0 && xf < x0 + w ? F.at<std::uint8_t>(y - y0, xf - x0)
                                                                     : B.at<std::uint8_t>(y, x + dB);
    }
  auto band_depths = [&](const StereoCloud& c) {
    std::size_t n = 0;
    for (int y = y0 + 5; y < y0 + h - 5; ++y)
      for (int x = x0 - (dF - dB) + 3; x < x0 - 3; ++x)
        n += std::isfinite(c.points[static_cast<std::size_t>(y) * size.width + x].z()) ? 1 : 0;
    return n;
  };
  const std::size_t band = static_cast<std::size_t>((h - 10) * (dF - dB - 6));
  StereoMatchOptions o;
  o.num_disparities = 64;
  o.uniqueness_ratio = 0;  // the left-right check alone
  o.speckle_window = 0;
  const auto with_lr = compute_stereo_cloud(left, right, cal, o);
  o.lr_max_diff_px = -1.0;
  const auto without_lr = compute_stereo_cloud(left, right, cal, o);
  // (SGBM's own aggregation already leaves most of the band without a match here, so this does not
  // isolate the left-right check: both must leave the band empty.)
  EXPECT_LT(band_depths(with_lr), band / 10) << band_depths(with_lr) << " of " << band;
  EXPECT_LT(band_depths(without_lr), band / 5) << band_depths(without_lr) << " of " << band;
  EXPECT_GT(with_lr.valid, static_cast<std::size_t>(0.6 * size.area()));  // the first 64 columns cannot match
  // The square and the background keep their depths: Z = f B / d.
  const auto& sq = with_lr.points[static_cast<std::size_t>(y0 + h / 2) * size.width + x0 + w / 2];
  const auto& bg = with_lr.points[static_cast<std::size_t>(20) * size.width + 250];
  EXPECT_NEAR(sq.z(), 400.0 * 0.1 / dF, 2e-3);
  EXPECT_NEAR(bg.z(), 400.0 * 0.1 / dB, 5e-3);
}

TEST(VisionStereoMatching, TexturelessImagesGiveNoDepth) {
  const cv::Size size(160, 120);
  const auto cal = ideal_rig(300.0, 0.06, size);
  const cv::Mat flat(size, CV_8UC1, cv::Scalar(90));
  const auto cloud = compute_stereo_cloud(flat, flat, cal, {});
  EXPECT_EQ(cloud.valid, 0u);
  EXPECT_EQ(dense_cloud(cloud).size(), 0u);
}

TEST(VisionStereoMatching, OrganizedPcdHasWidthHeightNaNsAndTheLeftCameraViewpoint) {
  StereoCloud c;
  c.width = 3;
  c.height = 2;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c.points.assign(6, Eigen::Vector3f(nan, nan, nan));
  c.points[4] = Eigen::Vector3f(0.1f, -0.2f, 0.9f);
  c.colors.assign(6, {10, 20, 30});
  c.valid = 1;
  const auto path = (test::scratch_dir("vision_stereo") / "organized.pcd").string();
  write_organized_pcd(path, c, "a comment", true);
  const std::string bytes = test::read_file(path);
  const auto header_end = bytes.find("DATA binary\n");
  ASSERT_NE(header_end, std::string::npos);
  const std::string header = bytes.substr(0, header_end);
  EXPECT_NE(header.find("# a comment\n"), std::string::npos);
  EXPECT_NE(header.find("WIDTH 3\nHEIGHT 2\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 6\n"), std::string::npos) << header;
  const std::string body = bytes.substr(header_end + 12);
  ASSERT_EQ(body.size(), 6u * 16u);
  float v[4];
  std::memcpy(v, body.data() + 4 * 16, 16);
  EXPECT_FLOAT_EQ(v[0], 0.1f);
  EXPECT_FLOAT_EQ(v[2], 0.9f);
  std::uint32_t rgb;
  std::memcpy(&rgb, &v[3], 4);
  EXPECT_EQ(rgb, (10u << 16) | (20u << 8) | 30u);
  std::memcpy(v, body.data(), 16);
  EXPECT_TRUE(std::isnan(v[0]));
  // The dense form keeps the one point and goes through the repository's writer and reader.
  const auto dense_path = (test::scratch_dir("vision_stereo") / "dense.pcd").string();
  io::write_pcd(dense_path, dense_cloud(c), true, true);
  const auto back = io::read_point_cloud(dense_path);
  ASSERT_EQ(back.size(), 1u);
  EXPECT_FLOAT_EQ(back.points[0].y(), -0.2f);
  EXPECT_EQ(back.colors[0][2], 30);
}

}  // namespace
}  // namespace robus::vision
