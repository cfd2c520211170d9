#pragma once
// Stereo images to an organized, coloured point cloud (OpenCV):
//   1. rectify both images with the calibration (initUndistortRectifyMap + remap),
//   2. semi-global matching (cv::StereoSGBM) left->right, and right->left on the mirrored pair
//      (the right view's disparity),
//   3. filters: left-right consistency (the right disparity at x - d must agree with d within
//      `lr_max_diff_px`), SGBM's uniqueness ratio and speckle filter, a texture threshold (the
//      grey-level standard deviation in the matching window), depth limits,
//   4. reprojectImageTo3D with Q, the points turned from the rectified left frame back into the
//      LEFT camera's optical frame (x right, y down, z forward; metres), colour from the
//      rectified left image.
// The cloud is organized: one point per rectified left pixel, row-major, NaN where there is no
// depth; its viewpoint is the left camera (the origin, identity orientation).
#include <cstdint>
#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

#include "io/point_cloud.h"
#include "vision/stereo_calibration.h"

namespace robus::vision {

struct StereoMatchOptions {
  int min_disparity = 0;
  int num_disparities = 128;     // multiple of 16
  int block_size = 5;            // odd
  int uniqueness_ratio = 10;     // percent
  int speckle_window = 100;      // pixels; 0 disables the speckle filter
  int speckle_range = 2;         // disparity levels
  double lr_max_diff_px = 1.0;   // left-right consistency; < 0 disables it
  double min_texture = 2.0;      // grey-level std in the block; <= 0 disables it
  double min_depth_m = 0.05;
  double max_depth_m = 10.0;
};

struct StereoCloud {
  int width = 0, height = 0;
  std::vector<Eigen::Vector3f> points;              // width * height, NaN where no depth
  std::vector<std::array<std::uint8_t, 3>> colors;  // width * height
  cv::Mat disparity;                                // CV_32F, px; NaN where rejected
  // The frame of the points: the left camera's (identity) or, after transform_cloud, another one;
  // the viewpoint is the left camera's pose in that frame.
  Eigen::Isometry3d camera_to_frame = Eigen::Isometry3d::Identity();
  // How many pixels each stage removed (a pixel counts at the first stage that rejects it).
  std::size_t valid = 0, no_match = 0, left_right = 0, low_texture = 0, out_of_range = 0;
};

// Computes the cloud of one rectifiable pair (8-bit grey or BGR images of the calibration's size).
// UsageError for bad options, std::invalid_argument for images of the wrong size.
StereoCloud compute_stereo_cloud(const cv::Mat& left, const cv::Mat& right, const StereoCalibration& calibration,
                                 const StereoMatchOptions& options = {});

// Stage 4 alone, for a disparity from elsewhere (e.g. fused over frames): `cloud.disparity` (CV_32F,
// px, NaN where none; width x height) to its points in the left camera's frame, the depth limits
// applied (a pixel beyond them gets a NaN disparity and counts in out_of_range); `valid` recounted,
// the colours kept.
void reproject_disparity(StereoCloud& cloud, const StereoCalibration& calibration, const StereoMatchOptions& options);

// Reads the images (InputError naming the file when unreadable or of the wrong size) and computes.
StereoCloud stereo_cloud_from_files(const std::string& left_path, const std::string& right_path,
                                    const StereoCalibration& calibration, const StereoMatchOptions& options = {});

// Puts the cloud into another frame (e.g. the robot's base, from hand-eye's camera_to_base).
void transform_cloud(StereoCloud& cloud, const Eigen::Isometry3d& camera_to_frame);

// camera_to_base from a hand-eye JSON (eye-to-hand), left_camera_to_phantom from phantom-sim's rig
// truth, or a JSON object {"camera_to_frame": 4x4}.
// InputError naming the file otherwise (an eye-in-hand result needs the arm's pose at capture).
Eigen::Isometry3d read_camera_transform(const std::string& path);

// The valid points only, as an io::PointCloud with colours and the left camera as viewpoint.
io::PointCloud dense_cloud(const StereoCloud& cloud);

// PCD v0.7, DATA binary, FIELDS x y z rgb, WIDTH x HEIGHT organized, NaN points where no depth,
// VIEWPOINT the left camera (0 0 0 1 0 0 0 in its own frame, its pose after transform_cloud), `comment` as '#' lines. Atomic, refuses to overwrite
// without `force`. (io::write_pcd writes unorganized clouds of finite points only.)
void write_organized_pcd(const std::string& path, const StereoCloud& cloud, const std::string& comment, bool force);

}  // namespace robus::vision
