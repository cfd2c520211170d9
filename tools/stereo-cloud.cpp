// stereo-cloud: a rectified stereo pair to an organized, coloured point cloud in the left
// camera's frame (semi-global matching, left-right consistency, texture filtering).
#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/provenance.h"
#include "io/point_cloud.h"
#include "vision/stereo_calibration.h"
#include "vision/stereo_matching.h"

int main(int argc, char** argv) {
  robus::Command cmd("stereo-cloud",
                     "Stereo pair to a coloured point cloud: rectify, semi-global matching (OpenCV SGBM), "
                     "left-right consistency and texture filtering, reprojection to 3D in the left camera's "
                     "optical frame (x right, y down, z forward, m). Organized (WIDTH x HEIGHT, NaN where "
                     "no depth) unless --dense.");
  std::string left, right, calibration_path;
  bool dense = false;
  std::string transform_path;
  robus::vision::StereoMatchOptions o;
  cmd.cli().add_option("LEFT", left, "Left image")->required();
  cmd.cli().add_option("RIGHT", right, "Right image")->required();
  cmd.add_output("Cloud (.pcd; with --dense also .ply)");
  cmd.cli().add_option("--calibration", calibration_path,
                       "stereo-calibrate's JSON, or an OpenCV FileStorage .yaml/.yml/.xml with K1 D1 K2 D2 R T "
                       "image_width image_height")->required();
  cmd.cli().add_option("--transform", transform_path,
                       "Put the cloud in another frame: hand-eye's eye-to-hand JSON (camera_to_base), phantom-sim's rig "
                       "truth (left_camera_to_phantom) or "
                       "{\"camera_to_frame\": 4x4}; the viewpoint becomes the camera's pose there");
  cmd.cli().add_flag("--dense", dense, "Write only the points with depth (an unorganized cloud)");
  cmd.cli().add_option("--num-disparities", o.num_disparities, "SGBM disparity range, a multiple of 16")->capture_default_str();
  cmd.cli().add_option("--min-disparity", o.min_disparity, "SGBM smallest disparity, px")->capture_default_str();
  cmd.cli().add_option("--block-size", o.block_size, "SGBM block size (odd), px")->capture_default_str();
  cmd.cli().add_option("--uniqueness", o.uniqueness_ratio, "SGBM uniqueness ratio, %")->capture_default_str();
  cmd.cli().add_option("--speckle-window", o.speckle_window, "SGBM speckle filter window, px (0: off)")->capture_default_str();
  cmd.cli().add_option("--lr-max-diff", o.lr_max_diff_px, "Left-right consistency tolerance, px (< 0: off)")->capture_default_str();
  cmd.cli().add_option("--min-texture", o.min_texture, "Least grey-level std in the block (<= 0: off)")->capture_default_str();
  cmd.cli().add_option("--min-depth", o.min_depth_m, "Nearest depth kept, m")->capture_default_str();
  cmd.cli().add_option("--max-depth", o.max_depth_m, "Farthest depth kept, m")->capture_default_str();

  return cmd.main(argc, argv, [&] {
    const std::string ext = robus::file_extension(cmd.output());
    if (ext != "pcd" && !(dense && ext == "ply"))
      throw robus::UsageError(cmd.output() + ": output must end in .pcd" + std::string(dense ? " or .ply" : ""));
    robus::check_output_writable(cmd.output(), cmd.force());
    const auto calib = robus::vision::read_stereo_calibration(calibration_path);
    const Eigen::Isometry3d to_frame = transform_path.empty() ? Eigen::Isometry3d::Identity()
                                                             : robus::vision::read_camera_transform(transform_path);
    auto cloud = robus::vision::stereo_cloud_from_files(left, right, calib, o);
    if (!transform_path.empty()) robus::vision::transform_cloud(cloud, to_frame);
    const std::string frame = transform_path.empty() ? "left camera optical frame (x right, y down, z forward), m"
                                                     : "the frame " + transform_path + " maps the camera into, m";
    const std::string comment = "robus stereo-cloud: " + frame + "\n" +
                                robus::provenance().to_json().dump();
    if (dense) {
      auto pc = robus::vision::dense_cloud(cloud);
      if (pc.size() == 0) throw robus::RuntimeFailure("no pixel has a depth: nothing to write");
      pc.comment = comment;
      robus::io::write_point_cloud(cmd.output(), pc, true, cmd.force());
    } else {
      robus::vision::write_organized_pcd(cmd.output(), cloud, comment, cmd.force());
    }
    const double total = static_cast<double>(cloud.width) * cloud.height;
    robus::log::info(cloud.width, "x", cloud.height, ": ", cloud.valid, " points with depth (",
                     100.0 * cloud.valid / total, " %); rejected: no match ", cloud.no_match, ", left-right ",
                     cloud.left_right, ", low texture ", cloud.low_texture, ", depth range ", cloud.out_of_range);
  });
}
