#pragma once
// The parts of a PLUS toolkit configuration file (PlusDeviceSet_*.xml) that volume
// reconstruction needs: the CoordinateDefinitions transforms and the VolumeReconstruction
// element (with its HoleFilling kernels). The XML is parsed by tinyxml2 (a UTF-8 byte-order mark,
// character references and entities as XML defines them; nesting deeper than tinyxml2's limit of
// 100 elements is refused, so no input can exhaust the stack).
#include <Eigen/Core>
#include <map>
#include <array>
#include <optional>
#include <string>
#include <vector>

namespace robus::volume {

struct PlusHoleFillingKernel {
  std::string type;                 // STICK, GAUSSIAN, GAUSSIAN_ACCUMULATION, DISTANCE_WEIGHT_INVERSE, NEAREST_NEIGHBOR
  int line = 0;
  int size = 3;                     // cube side (voxels) of neighbourhood kernels
  double stdev = 0.6667;            // Gaussian sigma (voxels)
  double minimum_known_ratio = 0.5; // share of known voxels a neighbourhood kernel needs
  int stick_length_limit = 9;       // voxels
  int number_of_sticks_to_use = 1;
};

struct PlusVolumeReconstruction {
  std::string image_frame = "Image";
  std::string reference_frame = "Reference";
  std::optional<Eigen::Vector3d> output_spacing;  // mm
  std::optional<Eigen::Vector3d> output_origin;   // mm
  std::optional<std::array<int, 6>> output_extent;
  std::optional<std::array<int, 2>> clip_origin, clip_size;  // pixels
  std::optional<std::array<double, 2>> fan_angles_deg, fan_origin_pixel;
  std::optional<double> fan_radius_start_pixel, fan_radius_stop_pixel;
  std::optional<std::string> interpolation;  // LINEAR or NEAREST_NEIGHBOR
  std::optional<std::string> compounding;    // MEAN, MAXIMUM, LATEST
  std::string optimization = "FULL";         // NONE, PARTIAL, FULL (PLUS's default when absent)
  bool optimization_given = false;
  bool fan_angles_auto_detect = false;       // EnableFanAnglesAutoDetect
  int line = 0;                              // of the <VolumeReconstruction> element
  std::optional<bool> fill_holes;
  std::optional<int> number_of_threads;
  std::optional<double> pixel_rejection_threshold;
  int skip_interval = 1;
  std::vector<PlusHoleFillingKernel> hole_filling;
};

struct PlusConfig {
  std::map<std::string, Eigen::Matrix4d> transforms;  // "ImageToProbe" -> matrix (mm)
  std::optional<PlusVolumeReconstruction> reconstruction;
};

// Throws InputError naming the file and the element/attribute at fault (with its line): malformed
// XML, a root other than <PlusConfiguration>, a missing or non-numeric attribute, a count or
// pixel index that is not a whole number, a transform that is not rigid/affine.
PlusConfig read_plus_config(const std::string& path);

// The same on the file's text already in memory; `path` names it in messages.
PlusConfig parse_plus_config(const std::string& text, const std::string& path);

}  // namespace robus::volume
