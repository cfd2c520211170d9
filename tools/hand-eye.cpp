// hand-eye: the camera registered to the robot from chessboard views at several robot poses
// (OpenCV calibrateHandEye for a camera on the flange, calibrateRobotWorldHandEye for a fixed one).
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "vision/hand_eye.h"
#include "vision/stereo_calibration.h"

int main(int argc, char** argv) {
  robus::Command cmd("hand-eye",
                     "Hand-eye calibration from chessboard images at robot poses: eye-in-hand (camera on the "
                     "flange: camera_to_gripper) or eye-to-hand (fixed camera: camera_to_base), with residuals.");
  std::string views_path, calibration_path, setup = "eye-in-hand";
  robus::vision::HandEyeOptions o;
  cmd.cli().add_option("VIEWS", views_path, "JSON: views [{image, gripper_to_base 4x4}] (schemas/hand-eye-views.schema.json)")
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
  cmd.cli().add_option("--min-views", o.min_views, "Views with the board needed")->capture_default_str()->check(CLI::Range(3, 10000));

  return cmd.main(argc, argv, [&] {
    o.setup = robus::vision::parse_hand_eye_setup(setup);
    robus::check_output_writable(cmd.output(), cmd.force());
    const auto calib = robus::vision::read_stereo_calibration(calibration_path);
    const auto views = robus::vision::read_hand_eye_views(views_path);
    const auto r = robus::vision::calibrate_hand_eye(views, calib, o, [](const std::string& w) { robus::log::warn(w); });
    nlohmann::json j = robus::vision::to_json(r);
    j["method"] = o.method;
    j["views"] = views_path;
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
