// stereo-cloud: rectified stereo pairs to organized, coloured point clouds in the left camera's
// frame (semi-global matching, left-right consistency, texture filtering): one pair, one cloud per
// pair of a sequence (image lists, printf patterns, videos), or one cloud fused over the sequence
// of a static scene (per pixel, the median of the disparities and the mean of those near it).
#include <memory>

#include "core/atomic_output.h"
#include "core/command.h"
#include "core/errors.h"
#include "core/log.h"
#include "core/progress.h"
#include "core/provenance.h"
#include "io/point_cloud.h"
#include "vision/stereo_calibration.h"
#include "vision/stereo_fusion.h"
#include "vision/stereo_matching.h"
#include "vision/stereo_sequence.h"

namespace {

// One cloud to `path`: organized PCD, or with `dense` the points with depth (PCD or PLY).
void write_cloud(const std::string& path, const robus::vision::StereoCloud& cloud, const std::string& comment,
                 bool dense, bool force) {
  if (!dense) {
    robus::vision::write_organized_pcd(path, cloud, comment, force);
    return;
  }
  auto pc = robus::vision::dense_cloud(cloud);
  if (pc.size() == 0) throw robus::RuntimeFailure(path + ": no pixel has a depth: nothing to write");
  pc.comment = comment;
  robus::io::write_point_cloud(path, pc, true, force);
}

void log_counts(const std::string& what, const robus::vision::StereoCloud& c) {
  const double total = static_cast<double>(c.width) * c.height;
  robus::log::info(what, c.width, "x", c.height, ": ", c.valid, " points with depth (", 100.0 * c.valid / total,
                   " %); rejected: no match ", c.no_match, ", left-right ", c.left_right, ", low texture ",
                   c.low_texture, ", depth range ", c.out_of_range);
}

}  // namespace

int main(int argc, char** argv) {
  robus::Command cmd("stereo-cloud",
                     "Stereo pairs to coloured point clouds: rectify, semi-global matching (OpenCV SGBM), "
                     "left-right consistency and texture filtering, reprojection to 3D in the left camera's "
                     "optical frame (x right, y down, z forward, m). Organized (WIDTH x HEIGHT, NaN where "
                     "no depth) unless --dense. One pair (LEFT RIGHT), or a sequence (--left/--right lists, "
                     "printf patterns or videos, --side-by-side VIDEO): one cloud per pair (-o a pattern, "
                     "e.g. cloud_%03d.pcd) or, for a static scene, one cloud fused over the pairs (--fuse).");
  std::string left, right, calibration_path, side_by_side;
  std::vector<std::string> lefts, rights;
  bool dense = false, fuse = false;
  std::string transform_path;
  robus::vision::StereoMatchOptions o;
  robus::vision::StereoFusionOptions fo;
  robus::vision::StereoSequenceSpec spec;
  cmd.cli().add_option("LEFT", left, "Left image (one pair)");
  cmd.cli().add_option("RIGHT", right, "Right image (one pair)");
  cmd.add_output("Cloud (.pcd; with --dense also .ply); for one cloud per pair a printf pattern (cloud_%03d.pcd, "
                 "numbered from --first)");
  cmd.cli().add_option("--left", lefts,
                       "Left images of a sequence: files, printf patterns (left_%03d.png, from --first up to the "
                       "first missing), or one video")->excludes("LEFT");
  cmd.cli().add_option("--right", rights, "Right images, paired with --left in order (or one video)")->excludes("RIGHT");
  cmd.cli().add_option("--side-by-side", side_by_side, "One video whose frames hold the left image in the left half, "
                       "the right in the right half")->excludes("LEFT", "--left", "--right");
  cmd.cli().add_option("--first", spec.first, "First index of the patterns (and of a -o pattern)")->capture_default_str();
  cmd.cli().add_flag("--fuse", fuse,
                     "A static scene: one cloud from the pairs' disparities, per pixel their median (the mean of "
                     "those near it, --fuse-inlier)");
  cmd.cli().add_option("--fuse-min-valid", fo.min_valid_fraction,
                       "--fuse: share of the pairs that must match a pixel")->capture_default_str()->check(CLI::Range(0.0, 1.0));
  cmd.cli().add_option("--fuse-max-spread", fo.max_spread_px,
                       "--fuse: largest median absolute deviation of a pixel's disparities, px (< 0: off)")->capture_default_str();
  cmd.cli().add_option("--fuse-inlier", fo.inlier_px,
                       "--fuse: the fused disparity is the mean of those within this of the median, px (0: the median)")
      ->capture_default_str();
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
    namespace vision = robus::vision;
    const std::string ext = robus::file_extension(cmd.output());
    if (ext != "pcd" && !(dense && ext == "ply"))
      throw robus::UsageError(cmd.output() + ": output must end in .pcd" + std::string(dense ? " or .ply" : ""));
    if (!left.empty() || !right.empty()) {
      if (left.empty() || right.empty()) throw robus::UsageError("LEFT RIGHT: give both images of the pair");
      spec.left = {left};
      spec.right = {right};
    } else {
      spec.left = lefts;
      spec.right = rights;
      spec.side_by_side = side_by_side;
    }
    const bool per_pair = vision::is_index_pattern(cmd.output());
    if (fuse && per_pair) throw robus::UsageError(cmd.output() + ": --fuse writes one cloud (-o without a pattern)");
    if (!per_pair) robus::check_output_writable(cmd.output(), cmd.force());
    const auto calib = vision::read_stereo_calibration(calibration_path);
    const Eigen::Isometry3d to_frame = transform_path.empty() ? Eigen::Isometry3d::Identity()
                                                             : vision::read_camera_transform(transform_path);
    // The whole sequence is checked (files, sizes, counts) before any cloud is computed or written.
    const auto seq = vision::open_stereo_sequence(spec, calib.image_size);
    const std::size_t n = seq->size();
    if (n > 1 && !fuse && !per_pair)
      throw robus::UsageError(std::to_string(n) + " pairs: give -o a pattern (e.g. cloud_%03d.pcd) for one cloud per "
                              "pair, or --fuse for one cloud of a static scene");
    std::vector<std::string> outputs;
    if (per_pair)
      for (std::size_t i = 0; i < n; ++i) {
        outputs.push_back(vision::format_index(cmd.output(), spec.first + static_cast<int>(i)));
        robus::check_output_writable(outputs.back(), cmd.force());
      }
    const std::string frame = transform_path.empty() ? "left camera optical frame (x right, y down, z forward), m"
                                                     : "the frame " + transform_path + " maps the camera into, m";
    const std::string provenance = robus::provenance().to_json().dump();
    if (n > 1) robus::log::info(n, " stereo pairs", fuse ? ", fused" : "");
    vision::StereoFusion fusion(fo);
    robus::ProgressBar bar("stereo-cloud", n);
    for (std::size_t i = 0; i < n; ++i) {
      cv::Mat l, r;
      seq->read(i, l, r);
      auto cloud = vision::compute_stereo_cloud(l, r, calib, o);
      bar.advance();
      if (fuse) {
        fusion.add(cloud);
        if (n > 1) robus::log::info("pair ", i + 1, "/", n, " (", seq->name(i), "): ", cloud.valid, " points with depth");
        continue;
      }
      if (!transform_path.empty()) vision::transform_cloud(cloud, to_frame);
      const std::string path = per_pair ? outputs[i] : cmd.output();
      const std::string pair = n > 1 || per_pair ? "pair " + std::to_string(i) + " of " + std::to_string(n) + ": " +
                                                       seq->name(i) + "\n" : std::string();
      write_cloud(path, cloud, "robus stereo-cloud: " + frame + "\n" + pair + provenance, dense, cmd.force());
      log_counts(per_pair ? path + ": " : std::string(), cloud);
    }
    bar.finish();
    if (!fuse) return;
    vision::StereoFusionStats st;
    auto cloud = fusion.fuse(calib, o, &st);
    if (!transform_path.empty()) vision::transform_cloud(cloud, to_frame);
    const std::string how = "fused: per-pixel median of the disparities of " + std::to_string(n) +
                            " pairs, the mean of those within " + std::to_string(fo.inlier_px) +
                            " px of it (a pixel matched in at least " + std::to_string(fo.min_valid_fraction) +
                            " of them, median absolute deviation at most " + std::to_string(fo.max_spread_px) +
                            " px), from " + seq->name(0) + (n > 1 ? " to " + seq->name(n - 1) : std::string()) + "\n";
    write_cloud(cmd.output(), cloud, "robus stereo-cloud: " + frame + "\n" + how + provenance, dense, cmd.force());
    robus::log::info("fused ", st.frames, " pairs: ", st.fused, " pixels kept, ", st.too_few, " matched in too few pairs, ",
                     st.spread, " whose pairs disagreed");
    log_counts("", cloud);
  });
}
