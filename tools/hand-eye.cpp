// hand-eye: the camera registered to the robot from chessboard views at several robot poses
// (OpenCV calibrateHandEye for a camera on the flange, calibrateRobotWorldHandEye for a fixed one).
// The poses are in the views file, or come from a session's probe_pose at each view's time (--session).
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "vision/hand_eye.h"
#include "vision/hand_eye_session.h"
#include "vision/stereo_calibration.h"

int main(int argc, char** argv) {
  robus::Command cmd("hand-eye",
                     "Hand-eye calibration from chessboard images at robot poses: eye-in-hand (camera on the "
                     "flange: camera_to_gripper) or eye-to-hand (fixed camera: camera_to_base), with residuals.");
  std::string views_path, calibration_path, setup = "eye-in-hand", session_path;
  robus::vision::HandEyeOptions o;
  robus::vision::SessionPoseOptions so;
  cmd.cli().add_option("VIEWS", views_path,
                       "JSON: views [{image, gripper_to_base 4x4 | t s | sample i}] (schemas/hand-eye-views.schema.json)")
      ->required();
  cmd.add_output("Result JSON (schemas/hand-eye.schema.json); - for stdout");
  cmd.cli().add_option("--calibration", calibration_path, "The camera's calibration (stereo-calibrate JSON/YAML: its left camera)")
      ->required();
  cmd.cli().add_option("--setup", setup, "eye-in-hand or eye-to-hand")->capture_default_str();
  cmd.cli().add_option("--cols", o.board.cols, "Chessboard inner corners per row")->required();
  cmd.cli().add_option("--rows", o.board.rows, "Chessboard inner corners per column")->required();
  cmd.cli().add_option("--square", o.board.square_m, "Square side, m")->required()->check(CLI::PositiveNumber);
  cmd.cli().add_option("--method", o.method, "eye-in-hand: tsai park horaud andreff daniilidis; eye-to-hand: shah li")
      ->capture_default_str();
  auto* session_opt = cmd.cli().add_option("--session", session_path,
                       "Session (HDF5) whose probe_pose gives the views' poses at their t (slerp + linear) or sample; "
                       "gripper = the stream's body (probe), base = its frame (phantom)");
  cmd.cli().add_option("--max-gap", so.max_gap_s, "--session: refuse a t whose neighbouring pose sample is farther, s")
      ->capture_default_str()->check(CLI::PositiveNumber)->needs(session_opt);
  cmd.cli().add_option("--time-offset", so.time_offset_s, "--session: pose time = view t + this, s")
      ->capture_default_str()->needs(session_opt);
  cmd.cli().add_option("--min-views", o.min_views, "Views with the board needed")->capture_default_str()->check(CLI::Range(3, 10000));

  return cmd.main(argc, argv, [&] {
    o.setup = robus::vision::parse_hand_eye_setup(setup);
    robus::check_output_writable(cmd.output(), cmd.force());
    const auto calib = robus::vision::read_stereo_calibration(calibration_path);
    auto views = robus::vision::read_hand_eye_views(views_path);
    nlohmann::json poses{{"source", "views"}};
    if (!session_path.empty()) {
      const auto sp = robus::vision::poses_from_session(views, views_path, session_path, so);
      poses = robus::vision::to_json(sp, so);
      robus::log::info(views.size(), " poses from ", session_path, "'s probe_pose: gripper = ", sp.gripper_frame,
                       ", base = ", sp.base_frame);
    } else {
      robus::vision::require_view_poses(views, views_path);
    }
    const auto r = robus::vision::calibrate_hand_eye(views, calib, o, [](const std::string& w) { robus::log::warn(w); });
    nlohmann::json j = robus::vision::to_json(r);
    j["method"] = o.method;
    j["views"] = views_path;
    j["poses"] = poses;
    // A simulated truth in the views file (phantom-sim hand-eye-views): the error against it.
    const nlohmann::json v = robus::io::read_json_file(views_path);
    if (v.contains("truth")) j["truth_error"] = robus::vision::truth_error(r, v["truth"], views_path);
    j["provenance"] = robus::provenance().to_json();
    robus::io::write_json_output(cmd.output(), j, "hand-eye", cmd.force());
    robus::log::info(r.residual_translation_m.size(), " views; residual rms ",
                     1e3 * j["residual_translation_m"]["rms"].get<double>(), " mm, ",
                     j["residual_rotation_deg"]["rms"].get<double>(), " deg",
                     j.contains("truth_error") ? "; against the truth " +
                         std::to_string(1e3 * j["truth_error"]["translation_m"].get<double>()) + " mm, " +
                         std::to_string(j["truth_error"]["rotation_deg"].get<double>()) + " deg" : std::string());
  });
}
