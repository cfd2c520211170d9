// phantom-sim: the digital abdominal phantom and its simulated sensors — stereo point
// clouds, ground truth, a synthetic expert's freehand exam, single B-mode frames and pictures.
#include <opencv2/imgcodecs.hpp>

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
#include "sim/bmode.h"
#include "sim/expert.h"
#include "sim/phantom.h"
#include "sim/rib_truth.h"
#include "sim/preview.h"
#include "sim/stereo_camera.h"
#include "sim/truth.h"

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
  freehand->add_option("--time-scale", time_scale, "Scale every move's duration (1 = about six minutes)")
      ->capture_default_str()->check(CLI::Range(0.01, 10.0));
  freehand->add_flag("--no-images", no_images, "Leave out the ultrasound stream");
  freehand->add_option("--image-width", img_w, "B-mode width (px)")->capture_default_str()->check(CLI::Range(32, 2048));
  freehand->add_option("--image-height", img_h, "B-mode height (px)")->capture_default_str()->check(CLI::Range(32, 2048));
  freehand->add_option("--image-rate", image_rate, "Images per second")->capture_default_str()->check(CLI::Range(0.5, 60.0));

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
    const sim::Phantom phantom;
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
