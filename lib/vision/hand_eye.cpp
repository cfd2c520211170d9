// Hand-eye calibration (see hand_eye.h).
#include "vision/hand_eye.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "core/errors.h"
#include "io/json_schema.h"

namespace robus::vision {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

cv::Mat cv_rot(const Eigen::Isometry3d& T) {
  cv::Mat R;
  const Eigen::Matrix3d M = T.linear();
  cv::eigen2cv(M, R);
  return R;
}
cv::Mat cv_trans(const Eigen::Isometry3d& T) {
  cv::Mat t;
  const Eigen::Vector3d v = T.translation();
  cv::eigen2cv(v, t);
  return t;
}
Eigen::Isometry3d iso(const cv::Mat& R, const cv::Mat& t) {
  Eigen::Matrix3d M;
  Eigen::Vector3d v;
  cv::Mat Rd, td;
  R.convertTo(Rd, CV_64F);
  t.convertTo(td, CV_64F);
  cv::cv2eigen(Rd, M);
  cv::cv2eigen(td.reshape(1, 3), v);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = M;
  T.translation() = v;
  return T;
}
double angle_deg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * kRadToDeg; }

}  // namespace

HandEyeSetup parse_hand_eye_setup(const std::string& name) {
  if (name == "eye-in-hand") return HandEyeSetup::kEyeInHand;
  if (name == "eye-to-hand") return HandEyeSetup::kEyeToHand;
  throw UsageError("--setup: '" + name + "' is not eye-in-hand or eye-to-hand");
}

HandEyeResult calibrate_hand_eye(const std::vector<HandEyeView>& views, const StereoCalibration& cam,
                                 const HandEyeOptions& o, const std::function<void(const std::string&)>& warn) {
  const BoardSpec& b = o.board;
  if (b.pattern != BoardPattern::kChessboard) throw UsageError("hand-eye: only a chessboard board is supported");
  std::vector<cv::Point3f> object;
  for (int r = 0; r < b.rows; ++r)
    for (int c = 0; c < b.cols; ++c) object.emplace_back(float(c * b.square_m), float(r * b.square_m), 0.0f);
  HandEyeResult out;
  out.setup = o.setup;
  std::vector<Eigen::Isometry3d> g2b, t2c;
  std::vector<double> reproj;
  for (const auto& v : views) {
    if (!v.pose_known) throw InputError(v.image, "the view has no robot pose (a t or a sample needs a session's poses)");
    std::error_code ec;
    if (!std::filesystem::is_regular_file(v.image, ec)) throw InputError(v.image, "cannot open (no such file)");
    const cv::Mat gray = cv::imread(v.image, cv::IMREAD_GRAYSCALE);
    if (gray.empty()) throw InputError(v.image, "not an image OpenCV can read");
    if (gray.size() != cam.image_size) throw InputError(v.image, "image size differs from the calibration's");
    std::vector<cv::Point2f> corners;
    if (!cv::findChessboardCorners(gray, cv::Size(b.cols, b.rows), corners,
                                   cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
      out.skipped.push_back(v.image);
      if (warn) warn("skipping " + v.image + ": board not found");
      continue;
    }
    double spacing = 1e9;
    for (int r = 0; r < b.rows; ++r)
      for (int c = 0; c + 1 < b.cols; ++c)
        spacing = std::min(spacing, static_cast<double>(cv::norm(corners[r * b.cols + c + 1] - corners[r * b.cols + c])));
    const int half = std::clamp(static_cast<int>(0.45 * spacing), 2, 11);
    cv::cornerSubPix(gray, corners, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 30, 0.01));
    // OpenCV's corner order is kept: a view whose order came reversed (the board turned by 180
    // degrees looks the same) shows up as a large residual in the output.
    cv::Mat rvec, tvec;
    if (!cv::solvePnP(object, corners, cam.left.K, cam.left.D, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE))
      throw RuntimeFailure(v.image + ": solvePnP failed");
    std::vector<cv::Point2f> proj;
    cv::projectPoints(object, rvec, tvec, cam.left.K, cam.left.D, proj);
    double ss = 0.0;
    for (std::size_t i = 0; i < proj.size(); ++i) ss += std::pow(cv::norm(proj[i] - corners[i]), 2);
    reproj.push_back(std::sqrt(ss / proj.size()));
    cv::Mat R;
    cv::Rodrigues(rvec, R);
    t2c.push_back(iso(R, tvec));
    g2b.push_back(v.gripper_to_base);
  }
  if (static_cast<int>(t2c.size()) < o.min_views)
    throw InputError(views.empty() ? std::string("(no views)") : views.front().image,
                     "only " + std::to_string(t2c.size()) + " views show the board, at least " +
                         std::to_string(o.min_views) + " are needed");
  std::vector<cv::Mat> Rg, tg, Rt, tt;
  for (std::size_t i = 0; i < t2c.size(); ++i) {
    Rt.push_back(cv_rot(t2c[i]));
    tt.push_back(cv_trans(t2c[i]));
  }
  if (o.setup == HandEyeSetup::kEyeInHand) {
    static const std::map<std::string, cv::HandEyeCalibrationMethod> methods = {
        {"tsai", cv::CALIB_HAND_EYE_TSAI}, {"park", cv::CALIB_HAND_EYE_PARK}, {"horaud", cv::CALIB_HAND_EYE_HORAUD},
        {"andreff", cv::CALIB_HAND_EYE_ANDREFF}, {"daniilidis", cv::CALIB_HAND_EYE_DANIILIDIS}};
    const auto m = methods.find(o.method);
    if (m == methods.end()) throw UsageError("--method: eye-in-hand takes tsai, park, horaud, andreff or daniilidis");
    for (const auto& T : g2b) {
      Rg.push_back(cv_rot(T));
      tg.push_back(cv_trans(T));
    }
    cv::Mat R, t;
    cv::calibrateHandEye(Rg, tg, Rt, tt, R, t, m->second);
    out.camera_to_gripper = iso(R, t);
    // The board in the base from every view; their mean (translation; the first view's rotation
    // projected) is the estimate, the spread the residual.
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    Eigen::Matrix3d rsum = Eigen::Matrix3d::Zero();
    for (std::size_t i = 0; i < g2b.size(); ++i) {
      const Eigen::Isometry3d Bi = g2b[i] * out.camera_to_gripper * t2c[i];
      mean += Bi.translation();
      rsum += Bi.linear();
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(rsum, Eigen::ComputeFullU | Eigen::ComputeFullV);
    Eigen::Matrix3d Rm = svd.matrixU() * svd.matrixV().transpose();
    if (Rm.determinant() < 0) Rm = -Rm;
    out.board_to_base.linear() = Rm;
    out.board_to_base.translation() = mean / static_cast<double>(g2b.size());
    for (std::size_t i = 0; i < g2b.size(); ++i) {
      // Predicted board in the camera against the observed one.
      const Eigen::Isometry3d pred = (g2b[i] * out.camera_to_gripper).inverse() * out.board_to_base;
      out.residual_translation_m.push_back((pred.translation() - t2c[i].translation()).norm());
      out.residual_rotation_deg.push_back(angle_deg(pred.linear().transpose() * t2c[i].linear()));
    }
  } else {
    static const std::map<std::string, cv::RobotWorldHandEyeCalibrationMethod> methods = {
        {"shah", cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH}, {"li", cv::CALIB_ROBOT_WORLD_HAND_EYE_LI}};
    const auto m = methods.find(o.method == "tsai" ? "shah" : o.method);
    if (m == methods.end()) throw UsageError("--method: eye-to-hand takes shah or li");
    // board_to_camera_i = base_to_camera * gripper_to_base_i * board_to_gripper: OpenCV's
    // world2cam_i = gripper2cam * base2gripper_i * world2base with "base2gripper" := gripper_to_base_i.
    for (const auto& T : g2b) {
      Rg.push_back(cv_rot(T));
      tg.push_back(cv_trans(T));
    }
    cv::Mat Rw, tw, Rc, tc;
    cv::calibrateRobotWorldHandEye(Rt, tt, Rg, tg, Rw, tw, Rc, tc, m->second);
    // OpenCV's base2world is here gripper -> board (the gripper takes the base's role), its
    // gripper2cam our base -> camera.
    const Eigen::Isometry3d gripper_to_board = iso(Rw, tw);
    const Eigen::Isometry3d base_to_camera = iso(Rc, tc);
    out.board_to_gripper = gripper_to_board.inverse();
    out.camera_to_base = base_to_camera.inverse();
    for (std::size_t i = 0; i < g2b.size(); ++i) {
      const Eigen::Isometry3d pred = base_to_camera * g2b[i] * out.board_to_gripper;
      out.residual_translation_m.push_back((pred.translation() - t2c[i].translation()).norm());
      out.residual_rotation_deg.push_back(angle_deg(pred.linear().transpose() * t2c[i].linear()));
    }
  }
  out.reprojection_px = reproj;
  return out;
}

std::vector<HandEyeView> read_hand_eye_views(const std::string& path) {
  const nlohmann::json j = io::read_json_file(path);
  io::validate_input_json(j, "hand-eye-views", path);
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  std::vector<HandEyeView> views;
  for (const auto& v : j["views"]) {
    HandEyeView hv;
    std::filesystem::path img = v["image"].get<std::string>();
    hv.image = img.is_absolute() ? img.string() : (dir / img).string();
    if (v.contains("t")) hv.t = v["t"].get<double>();
    if (v.contains("sample")) hv.sample = v["sample"].get<std::size_t>();
    if (!v.contains("gripper_to_base")) {
      hv.pose_known = false;
      views.push_back(hv);
      continue;
    }
    Eigen::Matrix4d M;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) M(r, c) = v["gripper_to_base"][r][c].get<double>();
    const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
    if (!M.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R.determinant() < 0)
      throw InputError(path, "gripper_to_base of " + hv.image + " is not a rigid transform");
    hv.gripper_to_base.matrix() = M;
    views.push_back(hv);
  }
  return views;
}

nlohmann::json matrix_json(const Eigen::Isometry3d& T) {
  auto m = nlohmann::json::array();
  for (int r = 0; r < 4; ++r) {
    auto row = nlohmann::json::array();
    for (int c = 0; c < 4; ++c) row.push_back(T.matrix()(r, c));
    m.push_back(row);
  }
  return m;
}

nlohmann::json truth_error(const HandEyeResult& r, const nlohmann::json& truth, const std::string& path) {
  const char* key = r.setup == HandEyeSetup::kEyeInHand ? "camera_to_gripper" : "camera_to_base";
  if (!truth.is_object() || !truth.contains(key) || !truth[key].is_array() || truth[key].size() != 4)
    throw InputError(path, std::string("truth has no 4x4 ") + key);
  Eigen::Matrix4d M;
  for (int i = 0; i < 4; ++i)
    for (int c = 0; c < 4; ++c) M(i, c) = truth[key][i][c].get<double>();
  Eigen::Isometry3d T(M);
  const Eigen::Isometry3d& est = r.setup == HandEyeSetup::kEyeInHand ? r.camera_to_gripper : r.camera_to_base;
  return {{"translation_m", (est.translation() - T.translation()).norm()},
          {"rotation_deg", angle_deg(est.linear().transpose() * T.linear())}};
}

nlohmann::json to_json(const HandEyeResult& r) {
  nlohmann::json j;
  j["format"] = "robus-hand-eye";
  j["setup"] = r.setup == HandEyeSetup::kEyeInHand ? "eye-in-hand" : "eye-to-hand";
  if (r.setup == HandEyeSetup::kEyeInHand) {
    j["camera_to_gripper"] = matrix_json(r.camera_to_gripper);
    j["board_to_base"] = matrix_json(r.board_to_base);
  } else {
    j["camera_to_base"] = matrix_json(r.camera_to_base);
    j["board_to_gripper"] = matrix_json(r.board_to_gripper);
  }
  auto stats = [](const std::vector<double>& v) {
    double s = 0.0, mx = 0.0;
    for (double x : v) {
      s += x * x;
      mx = std::max(mx, x);
    }
    return nlohmann::json{{"rms", v.empty() ? 0.0 : std::sqrt(s / v.size())}, {"max", mx}, {"per_view", v}};
  };
  j["residual_translation_m"] = stats(r.residual_translation_m);
  j["residual_rotation_deg"] = stats(r.residual_rotation_deg);
  j["reprojection_px"] = stats(r.reprojection_px);
  j["views_used"] = r.residual_translation_m.size();
  j["skipped"] = r.skipped;
  return j;
}

}  // namespace robus::vision
