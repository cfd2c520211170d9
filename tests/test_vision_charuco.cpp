// Stereo calibration from ChArUco boards: pairs rendered through two known pinhole cameras (the
// board image OpenCV draws, projected by the homography of each board pose), calibrated by
// calibrate_stereo, and the rig recovered against its truth (baseline in mm, focal length in px).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "test_support.h"
#include "vision/stereo_calibration.h"

namespace robus::vision {
namespace {

constexpr int kWidth = 640, kHeight = 480;
constexpr double kFocalPx = 700.0, kBaselineM = 0.075;
constexpr int kSquaresX = 7, kSquaresY = 5;
constexpr double kSquareM = 0.04, kMarkerM = 0.03;
constexpr int kBoardPxPerSquare = 120;  // drawn board resolution (well above the camera's)

// The board as OpenCV draws it: pixel (u, v) of `image` lies at board point (u, v) / px_per_m.
cv::Mat drawn_board() {
  auto board = cv::aruco::CharucoBoard::create(kSquaresX, kSquaresY, static_cast<float>(kSquareM),
                                               static_cast<float>(kMarkerM),
                                               cv::aruco::getPredefinedDictionary(cv::aruco::DICT_5X5_100));
  cv::Mat image;
  board->draw(cv::Size(kSquaresX * kBoardPxPerSquare, kSquaresY * kBoardPxPerSquare), image, 0, 1);
  return image;
}

// Image of the board seen by a pinhole camera (no distortion) with the board at board_to_camera:
// supersampled twice, then averaged down, on a grey background, with pixel noise.
cv::Mat render_view(const cv::Mat& board_image, const Eigen::Isometry3d& board_to_camera) {
  constexpr int kSuper = 2;
  const double px_per_m = kBoardPxPerSquare / kSquareM;
  Eigen::Matrix3d K;
  K << kFocalPx * kSuper, 0, (kWidth * kSuper - 1) / 2.0, 0, kFocalPx * kSuper, (kHeight * kSuper - 1) / 2.0, 0, 0, 1;
  // Camera pixel = K [r1 r2 t] (X, Y, 1) with X, Y in metres = (u, v) / px_per_m of the drawn board.
  Eigen::Matrix3d Rt;
  Rt.col(0) = board_to_camera.linear().col(0);
  Rt.col(1) = board_to_camera.linear().col(1);
  Rt.col(2) = board_to_camera.translation();
  Eigen::Matrix3d scale = Eigen::Matrix3d::Identity();
  scale(0, 0) = scale(1, 1) = 1.0 / px_per_m;
  const Eigen::Matrix3d H = K * Rt * scale;
  cv::Mat Hcv(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) Hcv.at<double>(r, c) = H(r, c);
  cv::Mat big, small;
  cv::warpPerspective(board_image, big, Hcv, cv::Size(kWidth * kSuper, kHeight * kSuper), cv::INTER_AREA,
                      cv::BORDER_CONSTANT, cv::Scalar(128));
  cv::resize(big, small, cv::Size(kWidth, kHeight), 0, 0, cv::INTER_AREA);
  cv::Mat noise(small.size(), CV_16S);
  cv::randn(noise, 0, 1.5);  // OpenCV's generator: seeded by the tests with cv::setRNGSeed
  cv::Mat out;
  small.convertTo(out, CV_16S);
  out += noise;
  out.convertTo(out, CV_8U);
  return out;
}

// Board poses in front of the left camera: 0.45..0.65 m away, turned up to ~30 degrees, the
// whole board inside both views.
std::vector<Eigen::Isometry3d> board_poses(int count, std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<Eigen::Isometry3d> poses;
  const Eigen::Vector3d centre_on_board(0.5 * kSquaresX * kSquareM, 0.5 * kSquaresY * kSquareM, 0.0);
  for (int i = 0; i < count; ++i) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = (Eigen::AngleAxisd(0.5 * u(rng), Eigen::Vector3d::UnitX()) *
                  Eigen::AngleAxisd(0.5 * u(rng), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(0.3 * u(rng), Eigen::Vector3d::UnitZ()))
                     .toRotationMatrix();
    const Eigen::Vector3d centre(0.5 * kBaselineM + 0.04 * u(rng), 0.03 * u(rng), 0.55 + 0.1 * u(rng));
    T.translation() = centre - T.linear() * centre_on_board;
    poses.push_back(T);
  }
  return poses;
}

// The rendered board's options, read with the given ArUco dictionary.
StereoCalibrationOptions charuco_options(const std::string& dictionary) {
  StereoCalibrationOptions o;
  o.board.pattern = BoardPattern::kCharuco;
  o.board.cols = kSquaresX;
  o.board.rows = kSquaresY;
  o.board.square_m = kSquareM;
  o.board.marker_m = kMarkerM;
  o.board.dictionary = dictionary;
  return o;
}

TEST(VisionCharucoCalibration, RecoversTheRigFromRenderedBoards) {
  const auto dir = test::scratch_dir("charuco");
  std::mt19937 rng(7);
  cv::setRNGSeed(7);
  const cv::Mat board = drawn_board();
  Eigen::Isometry3d left_to_right = Eigen::Isometry3d::Identity();
  left_to_right.translation() = Eigen::Vector3d(-kBaselineM, 0.0, 0.0);  // OpenCV's T: x_r = x_l + T
  std::vector<std::string> left, right;
  const auto poses = board_poses(10, rng);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const std::string l = (dir / ("l" + std::to_string(i) + ".png")).string();
    const std::string r = (dir / ("r" + std::to_string(i) + ".png")).string();
    ASSERT_TRUE(cv::imwrite(l, render_view(board, poses[i])));
    ASSERT_TRUE(cv::imwrite(r, render_view(board, left_to_right * poses[i])));
    left.push_back(l);
    right.push_back(r);
  }
  // One pair without a board in the right image: skipped, and named.
  const std::string blank = (dir / "blank.png").string();
  ASSERT_TRUE(cv::imwrite(blank, cv::Mat(kHeight, kWidth, CV_8U, cv::Scalar(128))));
  left.push_back(left.front());
  right.push_back(blank);

  StereoCalibrationOptions o = charuco_options("DICT_5X5_100");
  std::vector<std::string> warnings;
  const StereoCalibration c = calibrate_stereo(left, right, o, [&](const std::string& w) { warnings.push_back(w); });
  std::printf("ChArUco: %d pairs, RMS %.3f px, baseline %.3f mm (truth %.1f), fx %.2f px (truth %.1f)\n",
              c.pairs_used(), c.rms_reprojection_px, 1e3 * c.baseline_m(), 1e3 * kBaselineM, c.left.K.at<double>(0, 0),
              kFocalPx);
  EXPECT_EQ(c.pairs_used(), 10);
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("blank.png"), std::string::npos) << warnings[0];
  EXPECT_EQ(c.pairs.back().reason, "board not found in the right image");
  EXPECT_LT(c.rms_reprojection_px, 0.3);
  EXPECT_NEAR(c.baseline_m(), kBaselineM, 0.5e-3);  // within half a millimetre of 75 mm
  EXPECT_NEAR(c.left.K.at<double>(0, 0), kFocalPx, 0.01 * kFocalPx);
  EXPECT_NEAR(c.right.K.at<double>(1, 1), kFocalPx, 0.01 * kFocalPx);
  // The cameras are parallel: R within 0.2 degrees of the identity.
  const double trace = c.R.at<double>(0, 0) + c.R.at<double>(1, 1) + c.R.at<double>(2, 2);
  EXPECT_LT(std::acos(std::min(1.0, (trace - 1.0) / 2.0)) * 180.0 / M_PI, 0.2);
  // Corners seen in both images: most of the board's (kSquaresX-1)*(kSquaresY-1) = 24.
  for (const auto& p : c.pairs) {
    if (p.used) {
      EXPECT_GE(p.corners, 18) << p.left;
    }
  }
}

TEST(VisionCharucoCalibration, AnotherDictionaryFindsNoBoard) {
  const auto dir = test::scratch_dir("charuco-dict");
  std::mt19937 rng(3);
  cv::setRNGSeed(3);
  const cv::Mat board = drawn_board();
  std::vector<std::string> left, right;
  const auto poses = board_poses(5, rng);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    left.push_back((dir / ("l" + std::to_string(i) + ".png")).string());
    right.push_back((dir / ("r" + std::to_string(i) + ".png")).string());
    ASSERT_TRUE(cv::imwrite(left.back(), render_view(board, poses[i])));
    ASSERT_TRUE(cv::imwrite(right.back(), render_view(board, poses[i])));
  }
  StereoCalibrationOptions o = charuco_options("DICT_6X6_250");
  o.min_pairs = 3;
  EXPECT_THROW(calibrate_stereo(left, right, o), InputError);
}

}  // namespace
}  // namespace robus::vision
