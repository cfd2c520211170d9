#pragma once
// Stereo calibration of a two-camera rig from image pairs of a calibration board (OpenCV):
// board corners per image (chessboard: findChessboardCorners + cornerSubPix; ChArUco: aruco
// marker detection + corner interpolation), each camera calibrated alone (calibrateCamera),
// then both together (stereoCalibrate, the intrinsics refined from there), then rectified
// (stereoRectify, alpha 0: only valid pixels after rectification).
//
// Conventions (OpenCV's): R, T take a point from the LEFT camera's optical frame into the
// RIGHT camera's (x_right = R x_left + T); T is in metres when the board's square is given in
// metres; the baseline is |T|. R1/R2 rotate each camera's frame into its rectified frame,
// P1/P2 project rectified points, Q maps (x, y, disparity, 1) to rectified left 3D points.
//
// Policy for pairs where the board is not found in one or both images: the pair is skipped
// (recorded with the reason, and the tool warns naming the files) and calibration needs at least
// `min_pairs` good pairs; with `strict` the first such pair is an InputError naming the file.
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace robus::vision {

enum class BoardPattern { kChessboard, kCharuco };

struct BoardSpec {
  BoardPattern pattern = BoardPattern::kChessboard;
  // Chessboard: inner corners per row (cols) and per column (rows). ChArUco: squares.
  int cols = 9;
  int rows = 6;
  double square_m = 0.025;
  double marker_m = 0.0;              // ChArUco marker side; <= 0: 0.75 * square
  std::string dictionary = "DICT_5X5_100";  // ChArUco's ArUco dictionary (OpenCV's names)
};

struct StereoCalibrationOptions {
  BoardSpec board;
  int min_pairs = 5;     // good pairs needed
  bool strict = false;   // a pair without the board is an error instead of a skipped pair
  // cornerSubPix's half window, px; 0: 0.45 of the smallest corner spacing, at most 11 (OpenCV's
  // samples use 11 always, which reaches the neighbouring corners of a small or distant board).
  int subpix_half_window = 0;
};

struct CalibrationPair {
  std::string left, right;
  bool used = false;
  std::string reason;         // why not used ("board not found in the left image", ...)
  int corners = 0;            // corners used (ChArUco: those seen in both images)
  double rms_left_px = 0.0;   // per-view reprojection RMS after stereoCalibrate
  double rms_right_px = 0.0;
};

struct CameraIntrinsics {
  cv::Mat K;                  // 3x3 CV_64F
  cv::Mat D;                  // 1xN CV_64F (k1 k2 p1 p2 k3 ...)
  double rms_alone_px = 0.0;  // calibrateCamera's RMS for this camera alone
};

struct StereoCalibration {
  BoardSpec board;
  cv::Size image_size;
  CameraIntrinsics left, right;
  cv::Mat R, T, E, F;                 // 3x3, 3x1, 3x3, 3x3 CV_64F
  cv::Mat R1, R2, P1, P2, Q;          // 3x3, 3x3, 3x4, 3x4, 4x4 CV_64F
  cv::Rect roi_left, roi_right;       // valid pixels of each rectified image
  double rms_reprojection_px = 0.0;   // stereoCalibrate's total RMS over both cameras
  std::vector<CalibrationPair> pairs;

  double baseline_m() const;
  int pairs_used() const;
};

// Parses "chessboard" / "charuco"; UsageError otherwise.
BoardPattern parse_board_pattern(const std::string& name);
const char* board_pattern_name(BoardPattern p);

// Calibrates from the image files (left[i] pairs with right[i]). Unreadable images, images of
// different sizes, and too few good pairs are InputErrors naming the files; ChArUco with an
// unknown dictionary is a UsageError. `warn` (may be empty) is called for each skipped pair.
StereoCalibration calibrate_stereo(const std::vector<std::string>& left, const std::vector<std::string>& right,
                                   const StereoCalibrationOptions& options,
                                   const std::function<void(const std::string&)>& warn = {});

// The rectification (R1 R2 P1 P2 Q, ROIs) from the intrinsics and R, T already in `c`.
void rectify(StereoCalibration& c);

// JSON (schemas/stereo-calibration.schema.json, without provenance: the tool adds it).
nlohmann::json to_json(const StereoCalibration& c);
// OpenCV FileStorage YAML (or XML by extension) with OpenCV's names: K1 D1 K2 D2 R T E F R1 R2 P1
// P2 Q, image_width, image_height, rms, baseline. Atomic; refuses to overwrite without `force`.
void write_opencv_yaml(const std::string& path, const StereoCalibration& c, bool force);

// Reads a calibration written by stereo-calibrate (JSON), a simulated rig's truth (phantom-sim
// stereo-pair's robus-stereo-rig JSON), or an OpenCV FileStorage file (YAML /
// XML with at least K1 D1 K2 D2 R T and the image size; the rectification is computed when it is
// absent). InputError naming the file on any problem.
StereoCalibration read_stereo_calibration(const std::string& path);

}  // namespace robus::vision
