// Hand-eye calibration on board views rendered at known arm poses (both setups), and the cloud
// transform.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <opencv2/imgcodecs.hpp>

#include "io/json_schema.h"
#include "sim/simulated_arm.h"
#include "sim/stereo_camera.h"
#include "test_support.h"
#include "vision/hand_eye.h"
#include "vision/stereo_matching.h"

namespace robus::vision {
namespace {

// The simulated rig's left camera as a calibration (its true intrinsics and distortion).
StereoCalibration rig_calibration(const sim::StereoCameraOptions& co, const sim::StereoImageOptions& so) {
  StereoCalibration c;
  c.image_size = cv::Size(co.width, co.height);
  const double f = sim::focal_length_px(co);
  c.left.K = (cv::Mat_<double>(3, 3) << f, 0, 0.5 * co.width, 0, f, 0.5 * co.height, 0, 0, 1);
  c.left.D = (cv::Mat_<double>(1, 5) << so.k1, so.k2, 0, 0, 0);
  c.right = c.left;
  c.R = cv::Mat::eye(3, 3, CV_64F);
  c.T = (cv::Mat_<double>(3, 1) << -co.baseline_m, 0, 0);
  rectify(c);
  return c;
}

void run_setup(bool eye_in_hand) {
  sim::StereoCameraOptions co;
  sim::StereoImageOptions so;
  const auto hv = sim::render_hand_eye_views(co, so, eye_in_hand, 9, 6, 0.04, 8);
  const auto dir = test::scratch_dir("vision_hand_eye");
  std::vector<HandEyeView> views;
  for (std::size_t i = 0; i < hv.images.size(); ++i) {
    HandEyeView v;
    v.image = (dir / ((eye_in_hand ? "in_" : "to_") + std::to_string(i) + ".png")).string();
    cv::imwrite(v.image, hv.images[i]);
    v.gripper_to_base = hv.gripper_to_base[i];
    views.push_back(v);
  }
  HandEyeOptions o;
  o.setup = eye_in_hand ? HandEyeSetup::kEyeInHand : HandEyeSetup::kEyeToHand;
  o.board.square_m = 0.04;
  o.method = eye_in_hand ? "park" : "shah";
  const auto r = calibrate_hand_eye(views, rig_calibration(co, so), o);
  const Eigen::Isometry3d& est = eye_in_hand ? r.camera_to_gripper : r.camera_to_base;
  const Eigen::Isometry3d& truth = eye_in_hand ? hv.truth.camera_to_gripper : hv.truth.camera_to_base;
  EXPECT_LT((est.translation() - truth.translation()).norm(), 1e-3);
  EXPECT_LT(Eigen::AngleAxisd(est.linear().transpose() * truth.linear()).angle() * 180.0 / 3.14159265358979, 0.2);
  ASSERT_EQ(r.residual_translation_m.size(), 8u);
  for (double e : r.residual_translation_m) EXPECT_LT(e, 2e-3);
  auto j = to_json(r);
  EXPECT_TRUE(io::schema_errors(j, "hand-eye").empty());
  // A wrong robot pose for one view shows in its residual.
  views[3].gripper_to_base.translation().x() += 0.02;
  const auto bad = calibrate_hand_eye(views, rig_calibration(co, so), o);
  EXPECT_GT(*std::max_element(bad.residual_translation_m.begin(), bad.residual_translation_m.end()), 5e-3);
}

TEST(VisionHandEye, EyeInHandRecoversTheCameraOnTheFlange) { run_setup(true); }
TEST(VisionHandEye, EyeToHandRecoversTheFixedCamera) { run_setup(false); }

// The eye-to-hand views of the session: the stereo-pair rig's own left camera (pose, intrinsics,
// distortion), placed in the base frame by the bench's phantom placement; hand-eye recovers it,
// and through the placement it lands on the rig's true pose in the phantom frame.
TEST(VisionHandEye, EyeToHandViewsOfTheStereoRigRegisterItInThePhantomFrame) {
  sim::StereoCameraOptions co;
  co.baseline_m = 0.06;
  sim::StereoImageOptions so;
  // The views' camera is the one stereo-pair renders (a small pair: only its pose is compared).
  sim::StereoCameraOptions small = co;
  small.width = 64;
  small.height = 48;
  small.focal_px = sim::focal_length_px(co) * 0.1;
  const sim::Phantom phantom;
  const Eigen::Isometry3d left_to_phantom = sim::render_stereo_images(phantom, small, so).left_to_phantom;
  EXPECT_LT((sim::camera_to_phantom(co).matrix() - left_to_phantom.matrix()).norm(), 1e-12);

  const Eigen::Isometry3d phantom_to_base = sim::SimulatedArmOptions::default_phantom_placement();
  sim::EyeToHandSetup setup;
  setup.camera_to_base = phantom_to_base * left_to_phantom;
  setup.board_to_gripper = sim::EyeToHandSetup::default_board_to_gripper(9, 6, 0.025);
  int asked = 0;
  setup.accept = [&](const Eigen::Isometry3d& gripper_to_base, const Eigen::Isometry3d& board_to_base) {
    ++asked;
    EXPECT_TRUE((gripper_to_base * setup.board_to_gripper).isApprox(board_to_base, 1e-9));
    // Clear of the phantom: the flange 3 cm above its highest point.
    return (phantom_to_base.inverse() * gripper_to_base).translation().y() > phantom.options().height + 0.03;
  };
  const auto hv = sim::render_eye_to_hand_views(co, so, setup, 9, 6, 0.025, 8);
  ASSERT_EQ(hv.images.size(), 8u);
  EXPECT_GE(asked, 8);
  EXPECT_FALSE(hv.truth.eye_in_hand);
  EXPECT_TRUE(hv.truth.camera_to_base.isApprox(setup.camera_to_base, 1e-12));
  // Every view: the flange within the Panda's reach of its shoulder (0.855 m), the whole board in the image.
  const double f = sim::focal_length_px(co);
  for (const auto& g : hv.gripper_to_base) {
    EXPECT_LT((g.translation() - Eigen::Vector3d(0, 0, 0.333)).norm(), 0.855);
    EXPECT_GT((phantom_to_base.inverse() * g).translation().y(), phantom.options().height + 0.03);
    const Eigen::Isometry3d board_to_cam = setup.camera_to_base.inverse() * g * setup.board_to_gripper;
    for (double bx : {0.0, 0.2})
      for (double by : {0.0, 0.125}) {
        const Eigen::Vector3d p = board_to_cam * Eigen::Vector3d(bx, by, 0.0);
        ASSERT_GT(p.z(), 0.2);
        EXPECT_GT(f * p.x() / p.z() + 0.5 * co.width, 0.0);
        EXPECT_LT(f * p.x() / p.z() + 0.5 * co.width, co.width);
        EXPECT_GT(f * p.y() / p.z() + 0.5 * co.height, 0.0);
        EXPECT_LT(f * p.y() / p.z() + 0.5 * co.height, co.height);
      }
  }
  const auto dir = test::scratch_dir("vision_hand_eye_rig");
  std::vector<HandEyeView> views;
  for (std::size_t i = 0; i < hv.images.size(); ++i) {
    HandEyeView v;
    v.image = (dir / ("rig_" + std::to_string(i) + ".png")).string();
    cv::imwrite(v.image, hv.images[i]);
    v.gripper_to_base = hv.gripper_to_base[i];
    views.push_back(v);
  }
  HandEyeOptions o;
  o.setup = HandEyeSetup::kEyeToHand;
  o.board.square_m = 0.025;
  o.method = "shah";
  const auto r = calibrate_hand_eye(views, rig_calibration(co, so), o);
  const double deg = 180.0 / 3.14159265358979;
  EXPECT_LT((r.camera_to_base.translation() - setup.camera_to_base.translation()).norm(), 0.5e-3);
  EXPECT_LT(Eigen::AngleAxisd(r.camera_to_base.linear().transpose() * setup.camera_to_base.linear()).angle() * deg, 0.1);
  // The registration register-camera makes: the camera in the phantom frame, against the rig's truth.
  const Eigen::Isometry3d registered = phantom_to_base.inverse() * r.camera_to_base;
  EXPECT_LT((registered.translation() - left_to_phantom.translation()).norm(), 0.5e-3);
  EXPECT_LT(Eigen::AngleAxisd(registered.linear().transpose() * left_to_phantom.linear()).angle() * deg, 0.1);
  // A point of the belly 0.6 m along the optical axis lands within a millimetre.
  const Eigen::Vector3d belly(0.0, 0.0, 0.6);
  EXPECT_LT((registered * belly - left_to_phantom * belly).norm(), 1e-3);
}

TEST(VisionHandEye, CloudTransformMovesPointsAndViewpoint) {
  StereoCloud c;
  c.width = 2;
  c.height = 1;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  c.points = {Eigen::Vector3f(0.0f, 0.0f, 1.0f), Eigen::Vector3f(nan, nan, nan)};
  c.colors = {{1, 2, 3}, {0, 0, 0}};
  c.valid = 1;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(3.14159265358979 / 2, Eigen::Vector3d::UnitX()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(0.1, 0.2, 0.3);
  transform_cloud(c, T);
  EXPECT_NEAR(c.points[0].x(), 0.1f, 1e-6);
  EXPECT_NEAR(c.points[0].y(), 0.2f - 1.0f, 1e-6);
  EXPECT_NEAR(c.points[0].z(), 0.3f, 1e-6);
  EXPECT_TRUE(std::isnan(c.points[1].x()));
  const auto d = dense_cloud(c);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_NEAR(d.viewpoint_position.z(), 0.3, 1e-12);
}

}  // namespace
}  // namespace robus::vision
