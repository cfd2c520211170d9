#pragma once
// A simulated active-stereo depth camera (RealSense-like) looking down at the phantom on its
// table: one ray per pixel against the phantom (Phantom::raycast), the table top, the floor
// and a few objects beside the phantom (a box, a gel bottle, a folded towel), with the error
// model of a stereo camera:
//   - depth noise along the optical axis, sigma_z = z^2 / (f * baseline) * sigma_disparity
//     (about 1.2 mm at 0.6 m with the defaults),
//   - holes at grazing angles: a return is dropped with a probability that rises from 0 at
//     `grazing_onset_deg` to 1 at `grazing_cut_deg` (angle between the viewing ray and the
//     surface normal), and always beyond the cut,
//   - a small random dropout everywhere,
//   - flying pixels at depth edges (depths between the foreground and the background) and a
//     few isolated outliers,
//   - Lambertian colour from a light near the camera, with colour noise.
// Everything is a pure function of the options and the seed (a counter-based hash per pixel),
// so the same seed gives a bit-identical cloud whatever the number of threads.
//
// Camera frame (the viewpoint recorded in the cloud): the optical frame, x to the image right,
// y to the image bottom, z forward along the optical axis; `viewpoint_orientation` rotates
// optical-frame vectors into the phantom frame and `viewpoint_position` is the optical centre.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

#include "io/point_cloud.h"
#include "sim/phantom.h"

namespace robus::sim {

struct StereoCameraOptions {
  // Pose (phantom frame, m): above the phantom and a bit toward the feet, looking at the belly.
  Eigen::Vector3d position{0.0, 0.62, -0.30};
  Eigen::Vector3d look_at{0.0, 0.08, 0.0};
  Eigen::Vector3d up{0.0, 1.0, 0.0};      // world direction that appears toward the image top
  // Intrinsics.
  int width = 640;
  int height = 480;
  double fov_h_rad = 69.0 * 3.14159265358979323846 / 180.0;
  double focal_px = 0.0;                  // <= 0: derived from fov_h_rad and width
  // Stereo error model.
  double baseline_m = 0.05;
  double disparity_sigma_px = 0.08;
  double min_range_m = 0.10;              // depth (z in the camera) limits
  double max_range_m = 2.0;
  double grazing_onset_deg = 50.0;        // drop probability starts rising here
  double grazing_cut_deg = 80.0;          // and is 1 from here on
  double dropout_probability = 0.002;     // random holes anywhere
  double edge_jump_m = 0.015;             // a depth step larger than this is a depth edge
  double flying_pixel_probability = 0.25; // per foreground pixel at a depth edge
  double outlier_probability = 5e-5;      // isolated returns at a random depth
  double color_noise = 3.0;               // standard deviation per 8-bit channel
  // Scene.
  bool table = true;                      // the table top (a box under the phantom)
  double table_half_width_m = 0.45;       // x extent +-
  double table_z_min_m = -0.80;
  double table_z_max_m = 1.00;
  double table_thickness_m = 0.04;
  bool floor = true;                      // the room floor below the table
  double floor_y_m = -0.76;
  bool clutter = true;                    // box, gel bottle and towel beside the phantom
  std::uint64_t seed = 1;
  int threads = 0;                        // 0: hardware concurrency
};

// What a point of the simulated cloud is (ground truth for tests and figures).
enum class SurfaceLabel : std::uint8_t {
  kPhantomSkin = 0,
  kPhantomEndFace,
  kTable,
  kFloor,
  kBox,
  kBottle,
  kTowel,
  kFlyingPixel,  // interpolated between a foreground and a background surface
  kOutlier,      // a random depth on the ray
  kCount
};
const char* surface_label_name(SurfaceLabel label);

struct StereoRenderInfo {
  std::vector<SurfaceLabel> labels;       // one per output point
  std::vector<std::int32_t> pixel;        // row * width + column of each output point
  std::size_t pixels = 0;
  std::size_t misses = 0;                 // no surface within range
  std::size_t dropped_grazing = 0;
  std::size_t dropped_random = 0;
  std::size_t flying_pixels = 0;
  std::size_t outliers = 0;
  std::size_t label_counts[static_cast<int>(SurfaceLabel::kCount)] = {};
  double seconds = 0.0;                   // wall time of render_cloud
};

double focal_length_px(const StereoCameraOptions& o);
// Columns: the optical frame's x (image right), y (image down), z (forward) in the phantom frame.
Eigen::Matrix3d camera_rotation(const StereoCameraOptions& o);
// Standard deviation of the depth noise at depth z (m, along the optical axis).
double depth_sigma_m(const StereoCameraOptions& o, double z);

// Renders the cloud: points in the PHANTOM frame, in pixel order (row-major), colours, no
// normals, the camera viewpoint recorded. Throws UsageError for nonsensical options.
io::PointCloud render_cloud(const Phantom& phantom, const StereoCameraOptions& options = {},
                            StereoRenderInfo* info = nullptr);

// ---------------------------------------------------------------------------------------------
// What a passive stereo rig sees: a left/right pair of 8-bit colour images of the same scene
// (phantom, table, floor, clutter), ray cast per pixel through a pinhole camera with radial
// distortion (OpenCV's k1, k2; the image pixel is distorted, its ray the undistorted one), a
// procedural texture fixed to the surfaces (value noise of the 3D point, as a painted or
// pattern-projected phantom: a matcher needs texture), Lambertian shading from one light above
// the rig, and Gaussian pixel noise per camera. The LEFT camera is StereoCameraOptions' camera
// (pose, size, focal length); the right one sits `baseline_m` along the left's x axis with the
// same orientation and intrinsics. In OpenCV's convention R = I and T = (-baseline, 0, 0).
struct StereoImageOptions {
  double k1 = -0.05, k2 = 0.01;      // radial distortion of both cameras
  double pixel_noise = 1.5;          // grey levels (standard deviation, per channel)
  double texture_scale_m = 0.004;    // finest texture cell
  // Seed of the pixel noise alone (0: the camera's seed, which also draws the texture). Another
  // value renders the same scene and texture with new noise: the frames of a static scene.
  std::uint64_t noise_seed = 0;
};

struct StereoImages {
  cv::Mat left, right;               // CV_8UC3 BGR
  Eigen::Matrix3d K = Eigen::Matrix3d::Identity();
  Eigen::Isometry3d left_to_phantom = Eigen::Isometry3d::Identity();  // left optical frame -> phantom
  double baseline_m = 0.0;
  double k1 = 0.0, k2 = 0.0;
};

// `camera.baseline_m` is the rig's baseline; the depth-camera error model of render_cloud is not
// used. Deterministic for a seed.
StereoImages render_stereo_images(const Phantom& phantom, const StereoCameraOptions& camera = {},
                                  const StereoImageOptions& images = {});

// The rig's truth as JSON (schemas/stereo-rig.schema.json without provenance): image_size, left and
// right camera_matrix and distortion (k1 k2 p1 p2 k3), R, T_m, baseline_m (the keys of a
// stereo-calibrate JSON, which stereo-cloud reads), and left_camera_to_phantom (4x4).
nlohmann::json stereo_rig_json(const StereoImages& rig, int width, int height);

// Calibration board images from known poses: a chessboard of cols x rows INNER corners (squares of
// `square_m`, a one-square white margin) at `count` poses in front of the rig (0.3..0.65 m from the
// left camera, tilted up to about 35 degrees, inside both views), seen by both cameras of the rig
// (4x4 supersampled, the same distortion and pixel noise as render_stereo_images). The board frame:
// origin at the first inner corner, x along a row, y along a column (stereo-calibrate's corner order).
struct BoardView {
  cv::Mat left, right;                               // CV_8UC1
  Eigen::Isometry3d board_to_left = Eigen::Isometry3d::Identity();
};
std::vector<BoardView> render_board_views(const StereoCameraOptions& camera, const StereoImageOptions& images,
                                          int cols, int rows, double square_m, int count);

// One camera's (the left one's model) images of the board at given poses (board frame -> camera
// optical frame), e.g. the views of a camera on the robot's flange at several arm poses.
std::vector<cv::Mat> render_board_images(const StereoCameraOptions& camera, const StereoImageOptions& images, int cols,
                                         int rows, double square_m, const std::vector<Eigen::Isometry3d>& board_to_camera);

// Board views for hand-eye calibration with a known truth. eye_in_hand: the left camera of the rig
// on the flange at `camera_to_gripper`, the board fixed at `board_to_base`; eye_to_hand: the camera
// fixed at `camera_to_base`, the board on the flange at `board_to_gripper`. `count` robot poses are
// drawn so that the camera sees the whole board (0.3..0.6 m, tilted); images from render_board_images.
struct HandEyeTruth {
  bool eye_in_hand = true;
  Eigen::Isometry3d camera_to_gripper = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d board_to_base = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d camera_to_base = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d board_to_gripper = Eigen::Isometry3d::Identity();
};
struct HandEyeViews {
  HandEyeTruth truth;
  std::vector<Eigen::Isometry3d> gripper_to_base;
  std::vector<cv::Mat> images;
};
HandEyeViews render_hand_eye_views(const StereoCameraOptions& camera, const StereoImageOptions& images, bool eye_in_hand,
                                   int cols, int rows, double square_m, int count);

// Eye-to-hand views of a given fixed camera: `camera` (its size, focal length and, with `images`,
// distortion) at `camera_to_base`, e.g. the stereo rig's left camera (camera_to_phantom(camera))
// placed by the bench's base_from_phantom. The board on a bracket beside the flange, its printed
// side turned away from the flange (`board_to_gripper`). The board poses are drawn in front of the
// camera at min_depth_m..max_depth_m (whole in the image, tilted up to about 30 degrees), and kept
// only when `accept(gripper_to_base, board_to_base)` says the arm can hold it there (reach, joint
// limits, clear of the patient); an empty `accept` keeps every pose in view.
struct EyeToHandSetup {
  Eigen::Isometry3d camera_to_base = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d board_to_gripper = default_board_to_gripper();
  double min_depth_m = 0.25, max_depth_m = 0.45;
  std::function<bool(const Eigen::Isometry3d& gripper_to_base, const Eigen::Isometry3d& board_to_base)> accept;
  // A board of cols x rows inner corners of `square_m`: its plate beside the flange, the board's z
  // along the flange's x (the printed side facing -x), its centre 6 cm out along -x and 8 cm along z.
  static Eigen::Isometry3d default_board_to_gripper(int cols = 9, int rows = 6, double square_m = 0.025);
};
HandEyeViews render_eye_to_hand_views(const StereoCameraOptions& camera, const StereoImageOptions& images,
                                      const EyeToHandSetup& setup, int cols, int rows, double square_m, int count);

// The pose of `camera`'s optical frame in the phantom frame (x right, y down, z along the view):
// the left_to_phantom of render_stereo_images.
Eigen::Isometry3d camera_to_phantom(const StereoCameraOptions& camera);

// Error of a stereo cloud (points in the left camera's optical frame, m) against the true scene
// seen from `left_to_phantom`: each point's range along its pixel ray minus the true range of the
// first surface on that ray. Only rays whose first true surface is the phantom's skin count.
struct StereoCloudError {
  std::size_t points = 0, on_skin = 0, on_other = 0, no_surface = 0;
  double mean_abs_m = 0.0, median_abs_m = 0.0, p95_abs_m = 0.0, max_abs_m = 0.0, mean_signed_m = 0.0;
  // The signed error's median, and the share of skin points more than `gross_m` off. On the
  // phantom's pair the gross ones are 1.8 %, nine in ten of them farther than the skin (by 60 mm on
  // average: the matcher took the depth of what lies behind); they, not a scale error of the
  // calibration, make the signed mean +1.2 mm while the median is +0.3 mm.
  double median_signed_m = 0.0, gross_fraction = 0.0;
  double gross_m = 0.01;
};
StereoCloudError stereo_cloud_error(const Phantom& phantom, const io::PointCloud& cloud,
                                    const Eigen::Isometry3d& left_to_phantom, const StereoCameraOptions& scene = {});

}  // namespace robus::sim
