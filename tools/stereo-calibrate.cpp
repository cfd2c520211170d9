// stereo-calibrate: a stereo rig's intrinsics, distortion, extrinsics and rectification from image
// pairs of a chessboard or ChArUco board (OpenCV), with the reprojection errors per pair and in
// total, as JSON (and optionally OpenCV's FileStorage YAML).
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "vision/stereo_calibration.h"

int main(int argc, char** argv) {
  robus::Command cmd("stereo-calibrate",
                     "Stereo calibration from image pairs of a board: intrinsics, distortion, R/T between the "
                     "cameras, rectification (R1 R2 P1 P2 Q), reprojection errors. Pairs where the board is not "
                     "found are skipped with a warning naming them (--strict: refused).");
  std::string pattern = "chessboard", yaml_path;
  std::vector<std::string> left, right;
  robus::vision::StereoCalibrationOptions options;
  cmd.add_output("Calibration JSON (schemas/stereo-calibration.schema.json); - for stdout");
  cmd.cli().add_option("--pattern", pattern, "chessboard or charuco")->capture_default_str();
  cmd.cli().add_option("--cols", options.board.cols, "Chessboard: inner corners per row; ChArUco: squares per row")
      ->required();
  cmd.cli().add_option("--rows", options.board.rows, "Chessboard: inner corners per column; ChArUco: squares per column")
      ->required();
  cmd.cli().add_option("--square", options.board.square_m, "Side of a board square, m (the unit of T and the baseline)")
      ->required();
  cmd.cli().add_option("--marker", options.board.marker_m, "ChArUco: marker side, m (default 0.75 * square)");
  cmd.cli().add_option("--dictionary", options.board.dictionary, "ChArUco: ArUco dictionary")->capture_default_str();
  cmd.cli().add_option("--left", left, "Left images L1 L2 ...")->required()->expected(1, -1);
  cmd.cli().add_option("--right", right, "Right images R1 R2 ..., paired with --left in order")->required()->expected(1, -1);
  cmd.cli().add_option("--min-pairs", options.min_pairs, "Good pairs needed")->capture_default_str();
  cmd.cli().add_option("--subpix-window", options.subpix_half_window,
                       "Chessboard: cornerSubPix half window, px (0: from the corner spacing, at most 11)")
      ->capture_default_str()->check(CLI::Range(0, 50));
  cmd.cli().add_flag("--strict", options.strict, "Refuse (exit 2) any pair where the board is not found");
  cmd.cli().add_option("--yaml", yaml_path, "Also write OpenCV FileStorage (.yaml/.yml/.xml: K1 D1 K2 D2 R T E F R1 R2 P1 P2 Q)");

  return cmd.main(argc, argv, [&] {
    options.board.pattern = robus::vision::parse_board_pattern(pattern);
    robus::check_output_writable(cmd.output(), cmd.force());
    if (!yaml_path.empty()) robus::check_output_writable(yaml_path, cmd.force());
    const auto calib = robus::vision::calibrate_stereo(left, right, options,
                                                       [](const std::string& w) { robus::log::warn(w); });
    auto doc = robus::vision::to_json(calib);
    doc["provenance"] = robus::provenance().to_json();
    if (!yaml_path.empty()) robus::vision::write_opencv_yaml(yaml_path, calib, cmd.force());
    robus::io::write_json_output(cmd.output(), doc, "stereo-calibration", cmd.force());
    robus::log::info(calib.pairs_used(), " of ", calib.pairs.size(), " pairs used; RMS reprojection ",
                     calib.rms_reprojection_px, " px; baseline ", calib.baseline_m(), " m (",
                     calib.baseline_m() / calib.board.square_m, " squares)");
  });
}
