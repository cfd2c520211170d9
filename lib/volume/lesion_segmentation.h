#pragma once
// Seeded 3-D lesion segmentation in a compounded volume: confidence-connected region growing
// on a speckle-smoothed copy (normalised Gaussian convolution that ignores empty voxels) finds
// the lesion core; the surrounding tissue is measured in a shell around it and the final
// region grows from the seed up to the midpoint between lesion and surroundings (where a
// blurred edge really is), followed by a morphological closing and filling of enclosed holes; and the measurements the
// paper reports (mask volume, minimum bounding box, equivalent diameter, centroid).
#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/image_file.h"

namespace robus::volume {

struct LesionSegmentationOptions {
  Eigen::Vector3d seed_mm = Eigen::Vector3d::Zero();       // physical point in the lesion
  // Region of interest in mm (min corner, max corner); default a cube of roi_half_size_mm
  // around the seed.
  std::optional<std::array<double, 6>> roi_mm;
  double roi_half_size_mm = 25.0;
  double smoothing_sigma_mm = 1.0;   // speckle suppression before growing
  double seed_radius_mm = 3.0;       // initial statistics: voxels within this of the seed
  double multiplier = 2.5;           // accept |I - mean| <= multiplier * sd
  int iterations = 4;                // re-estimate mean and sd over the region
  int closing_radius_voxels = 1;
  // Shell around the core where the surrounding tissue is measured (mm from the core).
  double shell_inner_mm = 2.0, shell_outer_mm = 6.0;
};

struct LesionSegmentation {
  std::vector<std::uint8_t> mask;    // 1 inside, on `grid` (the ROI of the volume)
  io::ImageFile grid;                // geometry of the mask (voxels empty)
  std::size_t voxels = 0;
  double mask_volume_cm3 = 0;
  double bbox_volume_cm3 = 0;        // the smaller of the axis-aligned and principal-axes boxes
  double aabb_volume_cm3 = 0;
  double obb_volume_cm3 = 0;
  Eigen::Vector3d bbox_extent_mm = Eigen::Vector3d::Zero();  // of the box reported
  double equivalent_diameter_mm = 0;
  Eigen::Vector3d centroid_mm = Eigen::Vector3d::Zero();
  double mean_intensity = 0, sd_intensity = 0, lower = 0, upper = 0;
  double surrounding_intensity = 0, threshold = 0;  // edge: midpoint of lesion and surroundings
  bool touches_roi_boundary = false;
  nlohmann::json to_json() const;
};

// Throws InputError-like UsageError when the seed lies outside the volume or in an empty voxel.
LesionSegmentation segment_lesion(const io::ImageFile& volume, const LesionSegmentationOptions& options);

// PNG of the three orthogonal slices through the centroid with the mask contour drawn.
void write_mpr_png(const std::string& path, const io::ImageFile& volume, const LesionSegmentation& seg,
                   const LesionSegmentationOptions& options, bool force);

}  // namespace robus::volume
