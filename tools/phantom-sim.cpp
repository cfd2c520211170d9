// phantom-sim: the digital abdominal phantom and its simulated sensors — stereo point
// clouds, ground truth, a synthetic expert's freehand exam, single B-mode frames and pictures.
#include <filesystem>

#include <opencv2/imgcodecs.hpp>

#include "bench/simulated_bench.h"
#include "control/inverse_kinematics.h"
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "io/json_schema.h"
#include "io/mesh_io.h"
#include "io/point_cloud.h"
#include "io/session.h"
#include "scan/robot_loader.h"
#include "sim/arm_recording.h"
#include "sim/bmode.h"
#include "sim/expert.h"
#include "sim/lesion_list.h"
#include "sim/phantom.h"
#include "sim/rib_truth.h"
#include "sim/preview.h"
#include "sim/stereo_camera.h"
#include "sim/truth.h"
#include "vision/hand_eye.h"

using namespace robus;

namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Vector3d parse_vec3(const std::vector<double>& v, const std::string& what) {
  if (v.size() != 3) throw UsageError(what + " needs three numbers X,Y,Z");
  return {v[0], v[1], v[2]};
}

void write_png(const std::string& path, const cv::Mat& img, bool force) {
  if (file_extension(path) != "png") throw UsageError(path + ": output must be a .png file");
  AtomicOutput out(path, force);
  if (!cv::imwrite(out.temp_path(), img)) throw RuntimeFailure(path + ": cannot write PNG");
  out.commit();
}

// hand-eye-views --session: the arm's recording through the view poses as a session (probe_pose,
// frame "base", body "gripper": the simulated robot's own frames); returns each view's time.
std::vector<double> write_arm_recording(const std::string& path, const std::vector<Eigen::Isometry3d>& gripper_to_base,
                                        std::uint64_t seed, bool force) {
  sim::ArmRecordingOptions o;
  o.frame = "base";
  o.body = "gripper";
  sim::ArmRecording r = sim::record_arm_through(gripper_to_base, o);
  r.session.metadata["phantom"] = {{"truth", "phantom-sim hand-eye-views: the arm passes view i's pose at view_t[i]"},
                                   {"view_t_s", r.view_t}, {"rate_hz", o.rate_hz}, {"seed", seed}};
  io::write_session(path, r.session, force);
  return r.view_t;
}

sim::ProbeGeometry probe_geometry(int width, int height) {
  sim::ProbeGeometry g;
  g.width_px = width;
  g.height_px = height;
  return g;
}

struct ImageArgs {
  std::vector<double> pose, at;
  std::string plane = "sagittal";
  double tilt_t_deg = 0.0, tilt_b_deg = 0.0, press_mm = 3.0;
  std::uint64_t frame = 0;
};

Eigen::Isometry3d pose_from(const sim::Phantom& ph, const ImageArgs& a) {
  if (!a.pose.empty()) {
    if (a.pose.size() != 7) throw UsageError("--pose needs X,Y,Z,QW,QX,QY,QZ (m, unit quaternion)");
    Eigen::Quaterniond q(a.pose[3], a.pose[4], a.pose[5], a.pose[6]);
    if (std::abs(q.norm() - 1.0) > 1e-3) throw UsageError("--pose quaternion is not a unit quaternion");
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = q.normalized().toRotationMatrix();
    T.translation() = Eigen::Vector3d(a.pose[0], a.pose[1], a.pose[2]);
    return T;
  }
  std::vector<double> at = a.at.empty() ? std::vector<double>{0.03, -0.05} : a.at;
  if (at.size() != 2) throw UsageError("--at needs X,Z (m)");
  if (!ph.in_footprint(at[0], at[1])) throw UsageError("--at " + std::to_string(at[0]) + "," + std::to_string(at[1]) +
                                                       " is not on the phantom");
  if (a.plane != "sagittal" && a.plane != "transverse") throw UsageError("--plane is sagittal or transverse");
  return sim::probe_pose_on_skin(ph, at[0], at[1], a.plane, a.tilt_t_deg * kDeg, a.tilt_b_deg * kDeg, a.press_mm * 1e-3);
}

// Eye-to-hand views of the stereo rig's left camera (`co`, where stereo-pair puts it) on the bench:
// camera_to_base = base_from_phantom * left_camera_to_phantom, the board on the flange of the
// arm (the built-in Panda, or `robot_file`) at poses that its inverse kinematics reaches (0.1 rad
// inside every joint limit, from the configuration's start posture or a few others) with the board and the flange 3 cm or more above
// the phantom's highest point. `rig` gets the camera's truth, `joints` each view's joint angles.
sim::HandEyeViews eye_to_hand_views(const sim::Phantom& phantom, const sim::StereoCameraOptions& co,
                                    const sim::StereoImageOptions& so, const std::string& config_file,
                                    const std::string& robot_file, int cols,
                                    int rows, double square_m, int count, nlohmann::json& rig,
                                    std::vector<control::Vector7d>& joints) {
  bench::ToolConfiguration tc = bench::read_tool_configuration(config_file, "");
  const Eigen::Isometry3d phantom_to_base = tc.scan.base_from_phantom;
  const Eigen::Isometry3d base_to_phantom = phantom_to_base.inverse();
  const Eigen::Isometry3d left_to_phantom = sim::camera_to_phantom(co);
  tc.scan.tool = Eigen::Isometry3d::Identity();  // the board is held by the flange itself
  const control::RobotModel model = scan::load_robot_model(scan::read_robot_urdf(robot_file), tc.scan);
  control::RobotData data = model.make_data();
  control::InverseKinematicsOptions ik;
  ik.joint_margin_rad = 0.1;
  ik.max_iterations = 400;
  const control::Vector7d start = tc.bench.initial_q;
  std::vector<control::Vector7d> seeds{start};
  for (double j1 : {-0.8, 0.8}) {
    control::Vector7d q = start;
    q[0] = j1;
    seeds.push_back(q);
  }
  control::Vector7d bent = start;
  bent[3] = -1.6;
  bent[5] = 2.6;
  seeds.push_back(bent);
  const double clear_y = phantom.options().height + 0.03;
  const double bw = (cols - 1) * square_m, bh = (rows - 1) * square_m;
  sim::EyeToHandSetup setup;
  setup.camera_to_base = phantom_to_base * left_to_phantom;
  setup.board_to_gripper = sim::EyeToHandSetup::default_board_to_gripper(cols, rows, square_m);
  int unreachable = 0, too_low = 0;
  setup.accept = [&](const Eigen::Isometry3d& gripper_to_base, const Eigen::Isometry3d& board_to_base) {
    const Eigen::Isometry3d board_to_phantom = base_to_phantom * board_to_base;
    bool clear = (base_to_phantom * gripper_to_base).translation().y() > clear_y;
    for (double bx : {-square_m, bw + square_m})
      for (double by : {-square_m, bh + square_m}) clear = clear && (board_to_phantom * Eigen::Vector3d(bx, by, 0)).y() > clear_y;
    if (!clear) {
      ++too_low;
      return false;
    }
    for (const auto& seed : seeds) {
      const auto r = control::solve_inverse_kinematics(model, data, gripper_to_base, seed, start, ik);
      if (r.converged) {
        joints.push_back(r.q);
        return true;
      }
    }
    ++unreachable;
    return false;
  };
  auto hv = sim::render_eye_to_hand_views(co, so, setup, cols, rows, square_m, count);
  log::info("eye-to-hand: ", count, " board poses in view; ", too_low, " drawn too close to the phantom, ", unreachable,
            " out of the ", model.robot_name(), "'s reach");
  rig = {{"left_camera_to_phantom", vision::matrix_json(left_to_phantom)},
         {"phantom_to_base", vision::matrix_json(phantom_to_base)},
         {"camera_position_m", {co.position.x(), co.position.y(), co.position.z()}},
         {"look_at_m", {co.look_at.x(), co.look_at.y(), co.look_at.z()}},
         {"image_size", {co.width, co.height}},
         {"focal_px", sim::focal_length_px(co)},
         {"distortion", {so.k1, so.k2, 0.0, 0.0, 0.0}},
         {"robot", model.robot_name()},
         {"ik_joint_margin_rad", ik.joint_margin_rad},
         {"clearance_above_phantom_m", clear_y}};
  if (!config_file.empty()) rig["config"] = config_file;
  if (!robot_file.empty()) rig["robot_urdf"] = robot_file;
  return hv;
}

}  // namespace

int main(int argc, char** argv) {
  Command cmd("phantom-sim",
              "The digital abdominal phantom: stereo clouds, ground truth, a synthetic expert's freehand exam, "
              "B-mode frames and pictures. Every output is deterministic for a given --seed.");
  auto& cli = cmd.cli();
  cli.require_subcommand(1);
  cli.fallthrough();
  cmd.add_output("Output file (see each subcommand)");
  std::uint64_t seed = 1;
  cli.add_option("--seed", seed, "Seed of every random process")->capture_default_str();
  std::string lesions_path;
  cli.add_option("--lesions", lesions_path,
                 "Lesion list JSON (schemas/lesion-list.schema.json: kind, diameter_m, center_m, organ) placed "
                 "instead of the default five lesions, for every subcommand");

  // cloud
  auto* cloud = cli.add_subcommand("cloud", "Stereo-camera point cloud of the phantom on its table (.pcd or .ply)");
  std::vector<double> camera, look_at;
  int cam_w = 640, cam_h = 480;
  bool ascii = false, compressed = false;
  cloud->add_option("--camera", camera, "Camera position X,Y,Z (m, phantom frame)")->delimiter(',');
  cloud->add_option("--look-at", look_at, "Point the camera looks at X,Y,Z (m)")->delimiter(',');
  cloud->add_option("--width", cam_w, "Camera width in pixels")->capture_default_str()->check(CLI::Range(16, 4096));
  cloud->add_option("--height", cam_h, "Camera height in pixels")->capture_default_str()->check(CLI::Range(16, 4096));
  cloud->add_flag("--ascii", ascii, "Write ASCII instead of binary");
  cloud->add_flag("--compressed", compressed, "PCD: write DATA binary_compressed (PCL's LZF, as PCL and ROS tools do)")
      ->excludes("--ascii");

  // stereo-pair
  auto* pair = cli.add_subcommand("stereo-pair",
      "What a passive stereo rig sees: textured left (-o) and right (--right) colour images (.png) of the bench, "
      "and the rig's truth (--rig JSON: intrinsics, distortion, R, T, the left camera's pose; stereo-cloud reads it)");
  std::string right_path, rig_path;
  double baseline = 0.06, k1 = -0.05, k2 = 0.01, pixel_noise = 1.5, focal = 0.0;
  pair->add_option("--right", right_path, "Right image (.png)")->required();
  pair->add_option("--rig", rig_path, "The rig's truth (JSON, schemas/stereo-rig.schema.json)")->required();
  pair->add_option("--camera", camera, "Left camera position X,Y,Z (m, phantom frame)")->delimiter(',');
  pair->add_option("--look-at", look_at, "Point the left camera looks at X,Y,Z (m)")->delimiter(',');
  std::uint64_t noise_seed = 0;
  pair->add_option("--noise-seed", noise_seed,
                   "Seed of the pixel noise alone (0: --seed's): the same scene and texture with new noise, "
                   "the frames of a static scene")->capture_default_str();
  // The rig's camera model, shared by stereo-pair and stereo-boards.
  const auto add_rig_options = [&](CLI::App* sub) {
    sub->add_option("--width", cam_w, "Image width in pixels")->capture_default_str()->check(CLI::Range(16, 4096));
    sub->add_option("--height", cam_h, "Image height in pixels")->capture_default_str()->check(CLI::Range(16, 4096));
    sub->add_option("--focal", focal, "Focal length, px (default: from a 69 deg horizontal field of view)");
    sub->add_option("--baseline", baseline, "Baseline, m")->capture_default_str()->check(CLI::Range(0.005, 1.0));
    sub->add_option("--k1", k1, "Radial distortion k1 of both cameras")->capture_default_str();
    sub->add_option("--k2", k2, "Radial distortion k2 of both cameras")->capture_default_str();
    sub->add_option("--noise", pixel_noise, "Pixel noise, grey levels (std)")->capture_default_str()->check(CLI::Range(0.0, 50.0));
  };
  add_rig_options(pair);
  // ... and the model they describe.
  const auto rig_model = [&] {
    sim::StereoCameraOptions co;
    co.width = cam_w;
    co.height = cam_h;
    co.focal_px = focal;
    co.baseline_m = baseline;
    co.seed = seed;
    sim::StereoImageOptions so;
    so.k1 = k1;
    so.k2 = k2;
    so.pixel_noise = pixel_noise;
    return std::make_pair(co, so);
  };

  // stereo-boards
  auto* boards = cli.add_subcommand("stereo-boards",
      "Chessboard images for stereo-calibrate from known board poses, seen by the stereo-pair rig: "
      "PREFIX_left_NN.png, PREFIX_right_NN.png, and -o the rig's truth with the board poses (JSON)");
  std::string prefix;
  int board_cols = 9, board_rows = 6, board_count = 12;
  double board_square = 0.04;
  boards->add_option("--prefix", prefix, "Image path prefix")->required();
  boards->add_option("--count", board_count, "Views")->capture_default_str()->check(CLI::Range(1, 200));
  boards->add_option("--cols", board_cols, "Inner corners per row")->capture_default_str()->check(CLI::Range(2, 40));
  boards->add_option("--rows", board_rows, "Inner corners per column")->capture_default_str()->check(CLI::Range(2, 40));
  boards->add_option("--square", board_square, "Square side, m")->capture_default_str()->check(CLI::Range(0.002, 0.2));
  add_rig_options(boards);

  // hand-eye-views
  auto* hev = cli.add_subcommand("hand-eye-views",
      "Chessboard images of the rig's left camera at robot poses, for hand-eye: PREFIX_NN.png and -o the views JSON "
      "(image, gripper_to_base) with the truth (camera_to_gripper or camera_to_base). eye-to-hand: the stereo-pair "
      "rig's left camera where stereo-pair puts it (the same --camera, --look-at and camera options), the phantom on "
      "the bench at the scan configuration's calibration, the board on the flange of the arm (--robot) at poses its "
      "inverse kinematics reaches, clear of the phantom");
  std::string he_setup = "eye-in-hand", he_config, he_robot;
  hev->add_option("--prefix", prefix, "Image path prefix")->required();
  hev->add_option("--setup", he_setup, "eye-in-hand (camera on the flange) or eye-to-hand (fixed camera)")->capture_default_str();
  hev->add_option("--count", board_count, "Views")->capture_default_str()->check(CLI::Range(3, 200));
  hev->add_option("--cols", board_cols, "Inner corners per row")->capture_default_str()->check(CLI::Range(2, 40));
  hev->add_option("--rows", board_rows, "Inner corners per column")->capture_default_str()->check(CLI::Range(2, 40));
  hev->add_option("--square", board_square, "Square side, m")->capture_default_str()->check(CLI::Range(0.002, 0.2));
  hev->add_option("--camera", camera, "eye-to-hand: left camera position X,Y,Z (m, phantom frame; as stereo-pair)")
      ->delimiter(',');
  hev->add_option("--look-at", look_at, "eye-to-hand: point the left camera looks at X,Y,Z (m)")->delimiter(',');
  hev->add_option("--config", he_config, "eye-to-hand: scan configuration whose calibration places the phantom in the "
                                         "base frame (default: the bench's placement)");
  hev->add_option("--robot", he_robot, "eye-to-hand: URDF of the arm holding the board (default: the built-in Franka Panda)");
  add_rig_options(hev);
  std::string he_session;
  hev->add_option("--session", he_session,
                  "Also write the arm's recording through the view poses (a session, .h5: probe_pose at 100 Hz, frame "
                  "base, body gripper); the views then name their time t instead of gripper_to_base (hand-eye --session)");

  // stereo-error
  auto* serr = cli.add_subcommand("stereo-error",
      "Error of a stereo cloud (left camera frame; a dense PCD/PLY, e.g. stereo-cloud --dense) against the true skin "
      "of the rig's scene (JSON: mean, p95 along the rays)");
  std::string serr_cloud;
  serr->add_option("CLOUD", serr_cloud, "Cloud in the left camera's frame")->required();
  serr->add_option("--rig", rig_path, "The rig's truth (stereo-pair --rig)")->required();

  // mesh-error
  auto* merr = cli.add_subcommand("mesh-error",
      "Distance of a mesh's vertices (cloud2mesh, phantom frame) to the true skin on the supported region: the top "
      "skin 5 mm or more from the cut end faces, 10 mm or more above the table (JSON: mean, p95)");
  std::string merr_mesh;
  merr->add_option("MESH", merr_mesh, "Mesh (.ply) in the phantom frame")->required();

  // truth
  auto* truth = cli.add_subcommand("truth", "Ground truth JSON: rib boundary, lesions, organs, stiffness field");
  std::string mesh_path;
  double grid = 0.005;
  truth->add_option("--mesh", mesh_path, "Also write the true skin surface as PLY");
  truth->add_option("--grid-step", grid, "Stiffness grid spacing (m)")->capture_default_str()->check(CLI::Range(0.001, 0.05));

  // rib-error
  auto* rib_error = cli.add_subcommand("rib-error", "Error of a RIBS.json (probe-ribs) against the true rib boundary (JSON)");
  std::string ribs_path;
  rib_error->add_option("RIBS", ribs_path, "RIBS.json from probe-ribs")->required();

  // freehand
  auto* freehand = cli.add_subcommand("freehand", "A synthetic radiologist's detailed freehand exam (session .h5)");
  double time_scale = 1.0;
  bool no_images = false;
  int img_w = 256, img_h = 256;
  double image_rate = 7.0;
  double tracker_noise_scale = 1.0;
  freehand->add_option("--time-scale", time_scale, "Scale every move's duration (1 = about six minutes)")
      ->capture_default_str()->check(CLI::Range(0.01, 10.0));
  freehand->add_flag("--no-images", no_images, "Leave out the ultrasound stream");
  freehand->add_option("--image-width", img_w, "B-mode width (px)")->capture_default_str()->check(CLI::Range(32, 2048));
  freehand->add_option("--image-height", img_h, "B-mode height (px)")->capture_default_str()->check(CLI::Range(32, 2048));
  freehand->add_option("--image-rate", image_rate, "Images per second")->capture_default_str()->check(CLI::Range(0.5, 60.0));
  freehand
      ->add_option("--tracker-noise-scale", tracker_noise_scale,
                   "Scale the tracker's position and orientation noise (0 = exact poses; the dropouts stay)")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 10.0));

  // image
  auto* image = cli.add_subcommand("image", "One B-mode frame (.png) for a probe pose");
  ImageArgs ia;
  image->add_option("--pose", ia.pose, "Probe pose X,Y,Z,QW,QX,QY,QZ (probe frame: x array, y elevation, z toward the tail)")
      ->delimiter(',');
  image->add_option("--at", ia.at, "Or: skin position X,Z (m); the probe is placed on the skin, normal to it")->delimiter(',');
  image->add_option("--plane", ia.plane, "With --at: sagittal or transverse")->capture_default_str();
  image->add_option("--tilt-t", ia.tilt_t_deg, "With --at: tilt about the array axis (deg)");
  image->add_option("--tilt-b", ia.tilt_b_deg, "With --at: tilt about the elevation axis (deg)");
  image->add_option("--press", ia.press_mm, "With --at: indentation below the skin (mm; negative lifts)")->capture_default_str();
  image->add_option("--frame", ia.frame, "Frame index (electronic noise)");
  image->add_option("--image-width", img_w, "Width (px)")->capture_default_str();
  image->add_option("--image-height", img_h, "Height (px)")->capture_default_str();

  // preview
  auto* preview = cli.add_subcommand("preview", "Picture of the phantom (ribs, margin, organs, lesions) and a B-mode frame (.png)");
  preview->add_option("--at", ia.at, "Skin position X,Z of the sample frame")->delimiter(',');
  preview->add_option("--plane", ia.plane, "Plane of the sample frame")->capture_default_str();
  preview->add_option("--press", ia.press_mm, "Indentation of the sample frame (mm, default 10)");

  return cmd.main(argc, argv, [&] {
    sim::PhantomOptions phantom_options;
    if (!lesions_path.empty()) phantom_options.lesions = sim::read_lesion_list(lesions_path);
    const sim::Phantom phantom(phantom_options);
    check_output_writable(cmd.output(), cmd.force());
    if (cloud->parsed()) {
      const std::string ext = file_extension(cmd.output());
      if (ext != "pcd" && ext != "ply") throw UsageError(cmd.output() + ": cloud output must be .pcd or .ply");
      sim::StereoCameraOptions co;
      if (!camera.empty()) co.position = parse_vec3(camera, "--camera");
      if (!look_at.empty()) co.look_at = parse_vec3(look_at, "--look-at");
      co.width = cam_w;
      co.height = cam_h;
      co.seed = seed;
      log::info("rendering a ", cam_w, "x", cam_h, " stereo cloud");
      io::PointCloud pc = sim::render_cloud(phantom, co);
      pc.comment = "robus phantom-sim cloud; " + provenance().to_json().dump();
      if (compressed) {
        if (file_extension(cmd.output()) != "pcd") throw UsageError("--compressed needs a .pcd output");
        io::write_pcd(cmd.output(), pc, io::PcdData::kBinaryCompressed, cmd.force());
      } else {
        io::write_point_cloud(cmd.output(), pc, !ascii, cmd.force());
      }
      log::info("wrote ", pc.size(), " points to ", cmd.output());
    } else if (pair->parsed()) {
      if (file_extension(cmd.output()) != "png" || file_extension(right_path) != "png")
        throw UsageError("stereo-pair: -o and --right must be .png");
      if (file_extension(rig_path) != "json") throw UsageError(rig_path + ": --rig must be .json");
      check_output_writable(right_path, cmd.force());
      check_output_writable(rig_path, cmd.force());
      auto [co, so] = rig_model();
      so.noise_seed = noise_seed;
      if (!camera.empty()) co.position = parse_vec3(camera, "--camera");
      if (!look_at.empty()) co.look_at = parse_vec3(look_at, "--look-at");
      log::info("rendering a ", cam_w, "x", cam_h, " stereo pair, baseline ", baseline, " m");
      const sim::StereoImages rig = sim::render_stereo_images(phantom, co, so);
      nlohmann::json j = sim::stereo_rig_json(rig, cam_w, cam_h);
      j["pixel_noise"] = pixel_noise;
      j["seed"] = seed;
      if (noise_seed != 0) j["noise_seed"] = noise_seed;
      j["left_image"] = cmd.output();
      j["right_image"] = right_path;
      j["provenance"] = provenance().to_json();
      write_png(right_path, rig.right, cmd.force());
      write_png(cmd.output(), rig.left, cmd.force());
      io::write_json_output(rig_path, j, "stereo-rig", cmd.force());
    } else if (boards->parsed()) {
      if (file_extension(cmd.output()) != "json") throw UsageError(cmd.output() + ": stereo-boards writes .json");
      const auto [co, so] = rig_model();
      auto name = [&](const char* side, int i) {
        char b[32];
        std::snprintf(b, sizeof b, "_%s_%02d.png", side, i);
        return prefix + b;
      };
      for (int i = 0; i < board_count; ++i) {
        check_output_writable(name("left", i), cmd.force());
        check_output_writable(name("right", i), cmd.force());
      }
      log::info("rendering ", board_count, " board views (", board_cols, "x", board_rows, " inner corners, ",
                board_square, " m squares)");
      const auto views = sim::render_board_views(co, so, board_cols, board_rows, board_square, board_count);
      sim::StereoImages rig;
      const double f = sim::focal_length_px(co);
      rig.K << f, 0, 0.5 * cam_w, 0, f, 0.5 * cam_h, 0, 0, 1;
      rig.baseline_m = baseline;
      rig.k1 = k1;
      rig.k2 = k2;
      nlohmann::json j = sim::stereo_rig_json(rig, cam_w, cam_h);
      j["pixel_noise"] = pixel_noise;
      j["seed"] = seed;
      j["board"] = {{"pattern", "chessboard"}, {"cols", board_cols}, {"rows", board_rows}, {"square_m", board_square}};
      auto list = nlohmann::json::array();
      for (int i = 0; i < board_count; ++i) {
        const auto& v = views[static_cast<std::size_t>(i)];
        write_png(name("left", i), v.left, cmd.force());
        write_png(name("right", i), v.right, cmd.force());
        list.push_back({{"left", name("left", i)}, {"right", name("right", i)},
                        {"board_to_left_camera", vision::matrix_json(v.board_to_left)}});
      }
      j["boards"] = list;
      j["provenance"] = provenance().to_json();
      io::write_json_output(cmd.output(), j, "stereo-rig", cmd.force());
    } else if (hev->parsed()) {
      if (file_extension(cmd.output()) != "json") throw UsageError(cmd.output() + ": hand-eye-views writes .json");
      if (he_setup != "eye-in-hand" && he_setup != "eye-to-hand") throw UsageError("--setup: eye-in-hand or eye-to-hand");
      auto [co, so] = rig_model();
      if (!camera.empty()) co.position = parse_vec3(camera, "--camera");
      if (!look_at.empty()) co.look_at = parse_vec3(look_at, "--look-at");
      auto name = [&](int i) {
        char b[16];
        std::snprintf(b, sizeof b, "_%02d.png", i);
        return prefix + b;
      };
      for (int i = 0; i < board_count; ++i) check_output_writable(name(i), cmd.force());
      if (!he_session.empty()) check_output_writable(he_session, cmd.force());
      const auto mat = [](const Eigen::Isometry3d& T) { return robus::vision::matrix_json(T); };
      nlohmann::json rig_truth;
      std::vector<control::Vector7d> joints;
      const auto hv = he_setup == "eye-in-hand"
                          ? sim::render_hand_eye_views(co, so, true, board_cols, board_rows, board_square, board_count)
                          : eye_to_hand_views(phantom, co, so, he_config, he_robot, board_cols, board_rows, board_square,
                                              board_count, rig_truth, joints);
      const std::string dir = std::filesystem::path(cmd.output()).parent_path().string();
      const std::vector<double> view_t =
          he_session.empty() ? std::vector<double>{} : write_arm_recording(he_session, hv.gripper_to_base, seed, cmd.force());
      auto list = nlohmann::json::array();
      for (int i = 0; i < board_count; ++i) {
        const auto k = static_cast<std::size_t>(i);
        write_png(name(i), hv.images[k], cmd.force());
        nlohmann::json v{{"image", std::filesystem::relative(std::filesystem::absolute(name(i)),
                                                             std::filesystem::absolute(dir.empty() ? "." : dir)).string()}};
        if (view_t.empty())
          v["gripper_to_base"] = mat(hv.gripper_to_base[k]);
        else
          v["t"] = view_t[k];
        if (!joints.empty()) {
          const auto& q = joints[k];
          v["joints_rad"] = std::vector<double>(q.data(), q.data() + q.size());
        }
        list.push_back(v);
      }
      nlohmann::json truth;
      if (hv.truth.eye_in_hand)
        truth = {{"camera_to_gripper", mat(hv.truth.camera_to_gripper)}, {"board_to_base", mat(hv.truth.board_to_base)}};
      else
        truth = {{"camera_to_base", mat(hv.truth.camera_to_base)}, {"board_to_gripper", mat(hv.truth.board_to_gripper)}};
      if (!rig_truth.empty()) truth["rig"] = rig_truth;
      nlohmann::json j{{"setup", he_setup}, {"views", list}, {"truth", truth}, {"seed", seed},
                       {"provenance", provenance().to_json()}};
      if (!he_session.empty()) j["session"] = he_session;
      io::write_json_output(cmd.output(), j, "hand-eye-views", cmd.force());
    } else if (serr->parsed()) {
      const nlohmann::json rig = io::read_json_file(rig_path);
      io::validate_input_json(rig, "stereo-rig", rig_path);
      Eigen::Matrix4d M;
      for (int r = 0; r < 4; ++r)
        for (int c = 0; c < 4; ++c) M(r, c) = rig["left_camera_to_phantom"][r][c].get<double>();
      Eigen::Isometry3d T(M);
      const io::PointCloud pc = io::read_point_cloud(serr_cloud);
      const sim::StereoCloudError e = sim::stereo_cloud_error(phantom, pc, T);
      nlohmann::json j{{"cloud", serr_cloud}, {"rig", rig_path}, {"points", e.points}, {"on_skin", e.on_skin},
                       {"on_other", e.on_other}, {"no_surface", e.no_surface}, {"mean_abs_error_m", e.mean_abs_m},
                       {"median_abs_error_m", e.median_abs_m}, {"p95_abs_error_m", e.p95_abs_m},
                       {"max_abs_error_m", e.max_abs_m}, {"mean_signed_error_m", e.mean_signed_m},
                       {"median_signed_error_m", e.median_signed_m}, {"gross_error_fraction", e.gross_fraction},
                       {"gross_error_m", e.gross_m}, {"seed", seed}, {"provenance", provenance().to_json()}};
      if (e.on_skin == 0) throw InputError(serr_cloud, "no point of the cloud lies on a ray to the phantom's skin");
      log::info(serr_cloud, ": ", e.on_skin, " of ", e.points, " points on the skin; error mean ", 1e3 * e.mean_abs_m,
                " mm, p95 ", 1e3 * e.p95_abs_m, " mm, signed mean ", 1e3 * e.mean_signed_m, " mm, signed median ",
                1e3 * e.median_signed_m, " mm, ", 100.0 * e.gross_fraction, " % off by more than ", 1e3 * e.gross_m, " mm");
      io::write_json_output(cmd.output(), j, "stereo-error", cmd.force());
    } else if (merr->parsed()) {
      const io::TriangleMesh m = io::read_mesh_ply(merr_mesh);
      const double end_margin = 0.005, min_height = 0.01;
      const sim::MeshSkinError e = sim::mesh_skin_error(phantom, m.vertices, end_margin, min_height);
      if (e.supported == 0) throw InputError(merr_mesh, "no vertex lies on the supported region of the skin");
      nlohmann::json j{{"format", "robus-mesh-error"}, {"mesh", merr_mesh}, {"vertices", e.vertices},
                       {"supported_vertices", e.supported},
                       {"region", {{"end_margin_m", end_margin}, {"min_height_m", min_height},
                                   {"half_length_m", phantom.options().half_length}}},
                       {"mean_abs_error_m", e.mean_abs_m}, {"median_abs_error_m", e.median_abs_m},
                       {"p95_abs_error_m", e.p95_abs_m}, {"max_abs_error_m", e.max_abs_m},
                       {"mean_signed_error_m", e.mean_signed_m}, {"seed", seed}, {"provenance", provenance().to_json()}};
      log::info(merr_mesh, ": ", e.supported, " of ", e.vertices, " vertices on the supported skin; distance mean ",
                1e3 * e.mean_abs_m, " mm, p95 ", 1e3 * e.p95_abs_m, " mm, max ", 1e3 * e.max_abs_m, " mm");
      io::write_json_output(cmd.output(), j, "mesh-error", cmd.force());
    } else if (truth->parsed()) {
      if (!mesh_path.empty()) check_output_writable(mesh_path, cmd.force());
      sim::TruthOptions to;
      to.grid_step_m = grid;
      nlohmann::json j = sim::phantom_truth(phantom, to);
      if (!mesh_path.empty()) {
        const sim::SkinMesh sm = phantom.skin_mesh();
        io::TriangleMesh m;
        m.vertices = sm.vertices;
        m.normals = sm.normals;
        m.triangles = sm.triangles;
        io::write_mesh_ply(mesh_path, m, true, cmd.force(),
                           {"robus phantom-sim true skin, phantom RAS frame, metres",
                            "provenance " + provenance().to_json().dump()});
        j["skin"]["mesh"] = mesh_path;
      }
      j["seed"] = seed;
      j["provenance"] = provenance().to_json();
      io::write_json_output(cmd.output(), j, "phantom-truth", cmd.force());
    } else if (rib_error->parsed()) {
      const nlohmann::json ribs = io::read_json_file(ribs_path);
      io::validate_input_json(ribs, "ribs", ribs_path);
      nlohmann::json j = sim::rib_delineation_error(phantom, ribs);
      j["ribs"] = ribs_path;
      j["seed"] = seed;
      j["provenance"] = provenance().to_json();
      if (j["boundary_point_count"].get<int>() > 0)
        log::info(ribs_path, ": ", j["boundary_point_count"], " boundary points, mean error ",
                  1e3 * j["mean_abs_error_m"].get<double>(), " mm, max ", 1e3 * j["max_abs_error_m"].get<double>(),
                  " mm; ", j["touches_agreeing_with_truth"], "/", j["classified_touches"], " touches classed as the truth");
      io::write_json_output(cmd.output(), j, "rib-error", cmd.force());
    } else if (freehand->parsed()) {
      if (cmd.output() == "-") throw UsageError("freehand writes an HDF5 session: give -o SESSION.h5");
      sim::ExpertOptions eo;
      eo.seed = seed;
      eo.ft.seed = seed * 1000003ULL + 1;
      eo.tracker.seed = seed * 1000003ULL + 2;
      eo.tracker.position_noise_m *= tracker_noise_scale;
      eo.tracker.orientation_noise_rad *= tracker_noise_scale;
      eo.time_scale = time_scale;
      eo.image_rate_hz = image_rate;
      sim::BModeSimulator bmode(phantom, probe_geometry(img_w, img_h), seed);
      sim::FrameRenderer renderer;
      renderer.width = img_w;
      renderer.height = img_h;
      renderer.spacing_x_m = bmode.spacing_x_m();
      renderer.spacing_y_m = bmode.spacing_y_m();
      renderer.image_to_probe = bmode.image_to_probe();
      cv::Mat frame;
      renderer.render = [&](const Eigen::Isometry3d& pose, std::uint64_t k, std::uint8_t* pixels) {
        bmode.render(pose, k, frame);
        for (int r = 0; r < frame.rows; ++r) std::memcpy(pixels + r * frame.cols, frame.ptr(r), frame.cols);
      };
      ProgressBar bar("freehand exam", 1000);
      auto exam = sim::simulate_freehand_exam(phantom, eo, no_images ? nullptr : &renderer,
                                              [&](double f) { bar.set(static_cast<std::size_t>(f * 1000)); });
      bar.finish();
      exam.session.metadata["phantom"] = {{"truth", "phantom-sim truth"}, {"seed", seed}};
      if (!lesions_path.empty()) exam.session.metadata["phantom"]["lesions"] = sim::lesion_list_json(phantom.lesions());
      io::write_session(cmd.output(), exam.session, cmd.force());
      log::info("wrote ", cmd.output(), ": ", exam.duration_s, " s, ", exam.session.wrench->size(), " force samples, ",
                exam.session.probe_pose->size(), " poses, ",
                exam.session.ultrasound ? exam.session.ultrasound->size() : 0, " images, ",
                exam.session.annotations.size(), " annotations, true path ", exam.path_length_m, " m");
    } else if (image->parsed()) {
      sim::BModeSimulator bmode(phantom, probe_geometry(img_w, img_h), seed);
      cv::Mat frame;
      bmode.render(pose_from(phantom, ia), ia.frame, frame);
      write_png(cmd.output(), frame, cmd.force());
    } else if (preview->parsed()) {
      if (ia.at.empty()) ia.at = {0.068, phantom.rib_margin_z(0.068) - 0.004};
      if (ia.press_mm == 3.0) ia.press_mm = 10.0;  // pressed like the expert: the face couples fully
      sim::BModeSimulator bmode(phantom, probe_geometry(256, 256), seed);
      const Eigen::Isometry3d pose = pose_from(phantom, ia);
      cv::Mat frame;
      bmode.render(pose, 0, frame);
      sim::MapView view;
      cv::Mat map = sim::render_phantom_map(phantom, view);
      sim::draw_probe(map, phantom, view, pose, bmode.geometry().face_width_m(), cv::Scalar(0, 140, 255));
      char caption[160];
      std::snprintf(caption, sizeof caption, "B-mode at x=%.3f z=%.3f m, %s (orange probe)", ia.at[0], ia.at[1],
                    ia.plane.c_str());
      write_png(cmd.output(), sim::compose_preview(map, frame, caption), cmd.force());
    }
  });
}
