#pragma once
// The camera registered to the robot (OpenCV's hand-eye calibration) from views of a chessboard at
// several robot poses: each view's board pose in the camera (findChessboardCorners + cornerSubPix +
// solvePnP with the camera's intrinsics), then
//   - eye-in-hand (camera on the flange, board fixed in the room): cv::calibrateHandEye gives
//     camera -> gripper; the board's pose in the base follows,
//   - eye-to-hand (camera fixed, board on the flange): cv::calibrateRobotWorldHandEye with the
//     roles of base and gripper exchanged (board_to_camera_i = X * gripper_to_base_i * Y) gives
//     base -> camera (X) and board -> gripper (Y).
// Residuals: each view's board pose predicted through the chain against the observed one
// (translation in m, rotation in degrees), and the RMS reprojection error of solvePnP.
// Frames: "gripper" is the frame whose poses the robot reports (flange or tool), "base" the robot's
// base (or any fixed frame the poses are given in, e.g. the phantom's).
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "vision/stereo_calibration.h"

namespace robus::vision {

enum class HandEyeSetup { kEyeInHand, kEyeToHand };
HandEyeSetup parse_hand_eye_setup(const std::string& name);  // "eye-in-hand" / "eye-to-hand"; UsageError

struct HandEyeView {
  std::string image;
  Eigen::Isometry3d gripper_to_base = Eigen::Isometry3d::Identity();
  // Instead of gripper_to_base, the views file may name when the image was taken: its time `t` (s,
  // the session's clock) or a `sample` of the session's pose stream; the pose then comes from a
  // session (vision/hand_eye_session.h). Neither set: gripper_to_base is the view's own pose.
  std::optional<double> t;
  std::optional<std::size_t> sample;
  bool pose_known = true;  // false for a t or sample view until a session has supplied its pose
};

struct HandEyeOptions {
  HandEyeSetup setup = HandEyeSetup::kEyeInHand;
  BoardSpec board;               // a chessboard
  std::string method = "tsai";   // eye-in-hand: tsai park horaud andreff daniilidis; eye-to-hand: shah li
  int min_views = 3;
};

struct HandEyeResult {
  HandEyeSetup setup = HandEyeSetup::kEyeInHand;
  // eye-in-hand: camera -> gripper and board -> base; eye-to-hand: camera -> base and board -> gripper.
  Eigen::Isometry3d camera_to_gripper = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d board_to_base = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d camera_to_base = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d board_to_gripper = Eigen::Isometry3d::Identity();
  std::vector<double> residual_translation_m, residual_rotation_deg, reprojection_px;  // per view
  std::vector<std::string> skipped;  // views whose board was not found
};

// `camera` supplies the LEFT camera's intrinsics (the images are the left camera's).
HandEyeResult calibrate_hand_eye(const std::vector<HandEyeView>& views, const StereoCalibration& camera,
                                 const HandEyeOptions& options, const std::function<void(const std::string&)>& warn = {});

// The views file: {"setup": ..., "views": [{"image": PATH, "gripper_to_base": 4x4 | "t": s | "sample": i}, ...]};
// image paths relative to the file's directory. InputError naming the file on any problem.
std::vector<HandEyeView> read_hand_eye_views(const std::string& path);

nlohmann::json to_json(const HandEyeResult& r);  // schemas/hand-eye.schema.json without provenance
nlohmann::json matrix_json(const Eigen::Isometry3d& T);

// The estimate against a truth {camera_to_gripper | camera_to_base: 4x4}: {"translation_m", "rotation_deg"}
// of the camera's transform. InputError naming `path` when the truth lacks it.
nlohmann::json truth_error(const HandEyeResult& r, const nlohmann::json& truth, const std::string& path);

}  // namespace robus::vision
