// register-camera: a fixed camera's pose in the patient (phantom) frame, from hand-eye's eye-to-hand
// result (camera_to_base) and the phantom's placement in the robot's base frame (the scan
// configuration's calibration, the same execute-scan and probe-ribs move by): camera_to_frame =
// base_to_phantom * camera_to_base, which stereo-cloud --transform reads.
#include <cmath>

#include "bench/simulated_bench.h"
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "vision/hand_eye.h"

namespace {

constexpr double kPi = 3.14159265358979323846;

// A rigid 4x4 under `key` of the JSON file `path` (InputError naming the file otherwise).
Eigen::Isometry3d read_pose(const nlohmann::json& j, const char* key, const std::string& path) {
  if (!j.is_object() || !j.contains(key)) throw robus::InputError(path, std::string("has no ") + key + " (4x4)");
  const auto& m = j[key];
  Eigen::Matrix4d M;
  if (!m.is_array() || m.size() != 4) throw robus::InputError(path, std::string(key) + ": not a 4x4 matrix");
  for (int r = 0; r < 4; ++r) {
    if (!m[r].is_array() || m[r].size() != 4) throw robus::InputError(path, std::string(key) + ": not a 4x4 matrix");
    for (int c = 0; c < 4; ++c) {
      if (!m[r][c].is_number()) throw robus::InputError(path, std::string(key) + ": not a number");
      M(r, c) = m[r][c].get<double>();
    }
  }
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if (!M.allFinite() || (R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-4 || R.determinant() < 0)
    throw robus::InputError(path, std::string(key) + ": not a rigid transform");
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

}  // namespace

int main(int argc, char** argv) {
  robus::Command cmd("register-camera",
                     "A fixed camera registered to the patient: hand-eye's eye-to-hand camera_to_base and the phantom's "
                     "placement in the base frame (the scan configuration's calibration) give the camera's pose in the "
                     "phantom frame (camera_to_frame, 4x4, m), what stereo-cloud --transform, cloud2mesh, plan-sweep "
                     "and execute-scan work in. With --truth, its error against a simulated rig's truth.");
  std::string hand_eye_path, config_path, truth_path;
  double point_depth = 0.6;
  cmd.cli().add_option("HAND_EYE", hand_eye_path, "hand-eye --setup eye-to-hand result (schemas/hand-eye.schema.json)")
      ->required();
  cmd.add_output("Result JSON (schemas/camera-registration.schema.json); - for stdout");
  cmd.cli().add_option("--config", config_path,
                       "Scan configuration whose calibration (phantom_in_base) places the phantom in the base frame "
                       "(default: the simulated bench's placement, as execute-scan without --config)");
  cmd.cli().add_option("--truth", truth_path,
                       "The rig's truth (phantom-sim stereo-pair --rig: left_camera_to_phantom): record the error");
  cmd.cli()
      .add_option("--point-depth", point_depth, "With --truth: also the error of the point this far along the optical axis, m")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);

  return cmd.main(argc, argv, [&] {
    robus::check_output_writable(cmd.output(), cmd.force());
    const nlohmann::json he = robus::io::read_json_file(hand_eye_path);
    robus::io::validate_input_json(he, "hand-eye", hand_eye_path);
    if (!he.contains("camera_to_base"))
      throw robus::InputError(hand_eye_path, "not an eye-to-hand result (no camera_to_base): a camera on the flange "
                                             "moves with the arm and is registered per capture");
    const Eigen::Isometry3d camera_to_base = read_pose(he, "camera_to_base", hand_eye_path);
    const robus::bench::ToolConfiguration tc = robus::bench::read_tool_configuration(config_path, "");
    const Eigen::Isometry3d phantom_to_base = tc.scan.base_from_phantom;
    const Eigen::Isometry3d camera_to_frame = phantom_to_base.inverse() * camera_to_base;
    nlohmann::json j;
    j["format"] = "robus-camera-registration";
    j["format_version"] = "1.0";
    j["frame"] = "phantom";
    j["camera_to_frame"] = robus::vision::matrix_json(camera_to_frame);
    j["inputs"] = {{"hand_eye", hand_eye_path},
                   {"config", config_path.empty() ? "<bench placement>" : config_path},
                   {"camera_to_base", robus::vision::matrix_json(camera_to_base)},
                   {"phantom_to_base", robus::vision::matrix_json(phantom_to_base)}};
    std::string against;
    if (!truth_path.empty()) {
      const nlohmann::json rig = robus::io::read_json_file(truth_path);
      const Eigen::Isometry3d truth = read_pose(rig, "left_camera_to_phantom", truth_path);
      const double rot = Eigen::AngleAxisd(camera_to_frame.linear().transpose() * truth.linear()).angle() * 180.0 / kPi;
      const Eigen::Vector3d p(0.0, 0.0, point_depth);
      j["truth_error"] = {{"truth", truth_path},
                          {"translation_m", (camera_to_frame.translation() - truth.translation()).norm()},
                          {"rotation_deg", rot},
                          {"point_depth_m", point_depth},
                          {"point_m", (camera_to_frame * p - truth * p).norm()}};
      char b[160];
      std::snprintf(b, sizeof b, "; against the truth %.3f mm, %.4f deg (%.3f mm at %.2f m on the axis)",
                    1e3 * j["truth_error"]["translation_m"].get<double>(), rot,
                    1e3 * j["truth_error"]["point_m"].get<double>(), point_depth);
      against = b;
    }
    j["provenance"] = robus::provenance().to_json();
    robus::io::write_json_output(cmd.output(), j, "camera-registration", cmd.force());
    const Eigen::Vector3d t = camera_to_frame.translation();
    robus::log::info("camera at (", t.x(), ", ", t.y(), ", ", t.z(), ") m in the phantom frame", against);
  });
}
