// Hand-eye with the robot's poses from a session file: a session written with robus's session
// writer whose probe_pose passes through known view poses between its samples, board images
// rendered at those poses; the calibration from the session against the one from the poses
// themselves and against the truth, and the tool's refusals of bad views (exit 2, the views file
// and the view named, no output).
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>

#include "core/errors.h"
#include "io/json_schema.h"
#include "io/session.h"
#include "sim/arm_recording.h"
#include "sim/stereo_camera.h"
#include "test_support.h"
#include "vision/hand_eye.h"
#include "vision/hand_eye_session.h"

namespace robus::vision {
namespace {

namespace fs = std::filesystem;
constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = 180.0 / kPi;

void write_json(const std::string& path, const nlohmann::json& j) { std::ofstream(path) << j.dump(1); }

double angle_deg(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle() * kDeg; }

// The arm's recording through the view poses (sim/arm_recording.h: 100 Hz, each view's time
// between two samples of a straight pass), with a dropout (status 0) between views 2 and 3.
struct Trajectory {
  std::vector<double> view_t;
  double dropout_from = 0.0, dropout_to = 0.0;
  io::Session recorded;

  explicit Trajectory(const std::vector<Eigen::Isometry3d>& views) {
    sim::ArmRecording r = sim::record_arm_through(views);
    view_t = r.view_t;
    dropout_from = view_t[std::min<std::size_t>(2, view_t.size() - 1)] + 0.6;
    dropout_to = dropout_from + 0.1;
    auto& p = *r.session.probe_pose;
    for (std::size_t k = 0; k < p.size(); ++k)
      if (p.t[k] >= dropout_from && p.t[k] <= dropout_to) p.status[k] = 0;
    recorded = std::move(r.session);
  }
  const io::Session& session() const { return recorded; }
};

// The simulated rig's left camera as a calibration file (the rig's truth, read as stereo-calibrate's JSON).
std::string write_rig_calibration(const fs::path& dir, const sim::StereoCameraOptions& co, const sim::StereoImageOptions& so) {
  sim::StereoImages rig;
  const double f = sim::focal_length_px(co);
  rig.K << f, 0, 0.5 * co.width, 0, f, 0.5 * co.height, 0, 0, 1;
  rig.baseline_m = co.baseline_m;
  rig.k1 = so.k1;
  rig.k2 = so.k2;
  const std::string path = (dir / "rig.json").string();
  write_json(path, sim::stereo_rig_json(rig, co.width, co.height));
  return path;
}

struct Fixture {
  fs::path dir;
  sim::HandEyeViews hv;
  Trajectory traj{{Eigen::Isometry3d::Identity()}};
  std::string session, views_json, timed_json, calibration;
  StereoCalibration cal;
};

Fixture make_fixture(bool eye_in_hand) {
  Fixture f;
  f.dir = test::scratch_dir("vision_hand_eye_session") / (eye_in_hand ? "in" : "to");
  fs::create_directories(f.dir);
  sim::StereoCameraOptions co;
  sim::StereoImageOptions so;
  f.hv = sim::render_hand_eye_views(co, so, eye_in_hand, 9, 6, 0.04, 8);
  f.traj = Trajectory(f.hv.gripper_to_base);
  f.session = (f.dir / "arm.h5").string();
  io::write_session(f.session, f.traj.session(), true);
  auto views = nlohmann::json::array(), timed = nlohmann::json::array();
  for (std::size_t i = 0; i < f.hv.images.size(); ++i) {
    const std::string name = "view_" + std::to_string(i) + ".png";
    cv::imwrite((f.dir / name).string(), f.hv.images[i]);
    views.push_back({{"image", name}, {"gripper_to_base", matrix_json(f.hv.gripper_to_base[i])}});
    timed.push_back({{"image", name}, {"t", f.traj.view_t[i]}});
  }
  const nlohmann::json truth = eye_in_hand ? nlohmann::json{{"camera_to_gripper", matrix_json(f.hv.truth.camera_to_gripper)}}
                                           : nlohmann::json{{"camera_to_base", matrix_json(f.hv.truth.camera_to_base)}};
  const std::string setup = eye_in_hand ? "eye-in-hand" : "eye-to-hand";
  f.views_json = (f.dir / "views.json").string();
  f.timed_json = (f.dir / "timed.json").string();
  write_json(f.views_json, {{"setup", setup}, {"views", views}, {"truth", truth}});
  write_json(f.timed_json, {{"setup", setup}, {"views", timed}, {"truth", truth}});
  f.calibration = write_rig_calibration(f.dir, co, so);
  f.cal = read_stereo_calibration(f.calibration);
  return f;
}

void run_setup(bool eye_in_hand) {
  const Fixture f = make_fixture(eye_in_hand);
  auto listed = read_hand_eye_views(f.views_json);
  auto timed = read_hand_eye_views(f.timed_json);
  ASSERT_EQ(timed.size(), 8u);
  EXPECT_FALSE(timed[0].pose_known);
  EXPECT_THROW(require_view_poses(timed, f.timed_json), InputError);
  const SessionPoses sp = poses_from_session(timed, f.timed_json, f.session);
  EXPECT_EQ(sp.base_frame, "phantom");
  EXPECT_EQ(sp.gripper_frame, "probe");
  // The interpolated poses are the view poses (the passes are straight), though the nearest
  // sample is 0.6 mm or more away from each.
  const io::Session s = io::read_session(f.session);
  for (std::size_t i = 0; i < timed.size(); ++i) {
    EXPECT_LT((timed[i].gripper_to_base.translation() - listed[i].gripper_to_base.translation()).norm(), 1e-9) << i;
    EXPECT_LT(angle_deg(timed[i].gripper_to_base.linear().transpose() * listed[i].gripper_to_base.linear()), 1e-6) << i;
    const auto k = static_cast<std::size_t>(std::lround(f.traj.view_t[i] / 0.01));
    EXPECT_GT((s.probe_pose->position[k] - listed[i].gripper_to_base.translation()).norm(), 0.6e-3) << i;
  }
  HandEyeOptions o;
  o.setup = eye_in_hand ? HandEyeSetup::kEyeInHand : HandEyeSetup::kEyeToHand;
  o.board.square_m = 0.04;
  o.method = eye_in_hand ? "park" : "shah";
  const auto from_list = calibrate_hand_eye(listed, f.cal, o);
  const auto from_session = calibrate_hand_eye(timed, f.cal, o);
  const Eigen::Isometry3d& a = eye_in_hand ? from_list.camera_to_gripper : from_list.camera_to_base;
  const Eigen::Isometry3d& b = eye_in_hand ? from_session.camera_to_gripper : from_session.camera_to_base;
  const Eigen::Isometry3d& truth = eye_in_hand ? f.hv.truth.camera_to_gripper : f.hv.truth.camera_to_base;
  EXPECT_LT((a.translation() - b.translation()).norm(), 1e-6);
  EXPECT_LT(angle_deg(a.linear().transpose() * b.linear()), 1e-4);
  std::printf("%s from the session: %.4f mm / %.4f deg from the truth (from the list %.4f mm / %.4f deg; "
              "session vs list %.2e mm)\n", eye_in_hand ? "eye-in-hand" : "eye-to-hand",
              1e3 * (b.translation() - truth.translation()).norm(), angle_deg(b.linear().transpose() * truth.linear()),
              1e3 * (a.translation() - truth.translation()).norm(), angle_deg(a.linear().transpose() * truth.linear()),
              1e3 * (a.translation() - b.translation()).norm());
  EXPECT_LT((b.translation() - truth.translation()).norm(), 1e-3);
  EXPECT_LT(angle_deg(b.linear().transpose() * truth.linear()), 0.2);
  for (double e : from_session.residual_translation_m) EXPECT_LT(e, 2e-3);
}

TEST(VisionHandEyeSession, EyeInHandFromTheSessionMatchesTheListAndTheTruth) { run_setup(true); }
TEST(VisionHandEyeSession, EyeToHandFromTheSessionMatchesTheListAndTheTruth) { run_setup(false); }

TEST(VisionHandEyeSession, ASampleViewTakesThatSamplesPose) {
  const fs::path dir = test::scratch_dir("vision_hand_eye_session");
  Trajectory traj({Eigen::Isometry3d::Identity(), Eigen::Isometry3d(Eigen::Translation3d(0.1, 0.0, 0.0))});
  const io::Session s = traj.session();
  const std::string path = (dir / "two.h5").string();
  io::write_session(path, s, true);
  std::vector<HandEyeView> views(1);
  views[0].image = "x.png";
  views[0].sample = 123;
  const SessionPoses sp = poses_from_session(views, "views.json", path);
  EXPECT_DOUBLE_EQ(sp.pose_t[0], s.probe_pose->t[123]);
  EXPECT_LT((views[0].gripper_to_base.translation() - s.probe_pose->position[123]).norm(), 1e-12);
}

// The tool on the session: the result names the frames; bad views exit 2 naming the file and the view.
struct ToolRun {
  int code = -1;
  std::string err;
};
ToolRun run_hand_eye(const Fixture& f, const std::string& views, const std::string& out, const std::string& extra = "") {
  const std::string err = (f.dir / "stderr.txt").string();
  const std::string cmd = std::string(ROBUS_BIN_DIR) + "/hand-eye '" + views + "' --calibration '" + f.calibration +
                          "' --cols 9 --rows 6 --square 0.04 --method park -o '" + out + "' " + extra + " 2> '" + err + "'";
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, test::read_file(err)};
}

TEST(VisionHandEyeSession, TheToolTakesTheSessionAndRefusesBadViews) {
  const Fixture f = make_fixture(true);
  const std::string ok = (f.dir / "result.json").string();
  const ToolRun good = run_hand_eye(f, f.timed_json, ok, "--session '" + f.session + "'");
  ASSERT_EQ(good.code, 0) << good.err;
  const nlohmann::json r = io::read_json_file(ok);
  EXPECT_EQ(r["poses"]["source"], "session");
  EXPECT_EQ(r["poses"]["base_frame"], "phantom");
  EXPECT_EQ(r["poses"]["gripper_frame"], "probe");
  EXPECT_LT(r["truth_error"]["translation_m"].get<double>(), 1e-3);
  EXPECT_LT(r["truth_error"]["rotation_deg"].get<double>(), 0.2);

  nlohmann::json timed = io::read_json_file(f.timed_json);
  auto bad = [&](const std::string& name, const std::function<void(nlohmann::json&)>& edit, const std::string& extra,
                 const std::string& expect) {
    nlohmann::json j = timed;
    edit(j);
    const std::string views = (f.dir / name).string(), out = (f.dir / (name + ".out.json")).string();
    write_json(views, j);
    const ToolRun run = run_hand_eye(f, views, out, extra);
    EXPECT_EQ(run.code, 2) << name << ": " << run.err;
    EXPECT_NE(run.err.find(views), std::string::npos) << name << ": " << run.err;
    EXPECT_NE(run.err.find(expect), std::string::npos) << name << ": " << run.err;
    EXPECT_FALSE(fs::exists(out)) << name;
  };
  const std::string with_session = "--session '" + f.session + "'";
  bad("late.json", [](nlohmann::json& j) { j["views"][5]["t"] = 99.0; }, with_session,
      "view 5 (view_5.png): t = 99 s is outside the recording of " + f.session);
  bad("dropout.json", [&](nlohmann::json& j) { j["views"][3]["t"] = f.traj.dropout_from + 0.035; }, with_session,
      "view 3 (view_3.png): t = ");
  bad("dropout2.json", [&](nlohmann::json& j) { j["views"][3]["t"] = f.traj.dropout_from + 0.035; }, with_session,
      "falls in a pose dropout");
  bad("past.json", [](nlohmann::json& j) { j["views"][2].erase("t"); j["views"][2]["sample"] = 100000; }, with_session,
      "view 2 (view_2.png): sample 100000 is past the last");
  bad("nosession.json", [](nlohmann::json&) {}, "", "view 0 (view_0.png) names a time, not a pose: give --session");
  bad("mixed.json", [&](nlohmann::json& j) { j["views"][1]["gripper_to_base"] = matrix_json(Eigen::Isometry3d::Identity()); j["views"][1].erase("t"); },
      with_session, "view 1 (view_1.png) gives its own gripper_to_base");
  bad("both.json", [&](nlohmann::json& j) { j["views"][1]["sample"] = 3; }, with_session, "does not match schema");
}

}  // namespace
}  // namespace robus::vision
