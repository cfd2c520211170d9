#pragma once
// Seeded 3-D lesion segmentation in a compounded volume, by region growing on intensity:
// the volume is speckle-smoothed (normalised Gaussian convolution that ignores empty voxels);
// a priority flood from the seed gives, for every threshold at once, the connected region of
// voxels at least that bright (or dark) that holds the seed; the threshold chosen is the one
// whose region is the most stable (smallest relative volume change over +-delta grey levels,
// as in MSER) among regions that stay inside the ROI. Then a morphological closing, filling of
// enclosed holes and the boundary refinement (volume/lesion_boundary.h: the edge along rays from
// the region's centre, a border echo's crest or the half-level); and the measurements
// the paper reports (mask volume, minimum bounding box, equivalent diameter, centroid).
#include <Eigen/Core>
#include <array>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/image_file.h"
#include "volume/lesion_boundary.h"

namespace robus::volume {

enum class LesionPolarity { kAuto, kBright, kDark };

struct LesionSegmentationOptions {
  Eigen::Vector3d seed_mm = Eigen::Vector3d::Zero();       // physical point in the lesion
  // Region of interest in mm (min corner, max corner); default a cube of roi_half_size_mm
  // around the seed.
  std::optional<std::array<double, 6>> roi_mm;
  double roi_half_size_mm = 25.0;
  double smoothing_sigma_mm = 1.0;   // speckle suppression before growing
  double seed_radius_mm = 3.0;       // seed statistics: voxels within this of the seed
  LesionPolarity polarity = LesionPolarity::kAuto;  // auto: seed mean against the ROI median
  double stability_delta = 4.0;      // grey levels either side of a threshold for its stability
  double min_volume_mm3 = 20.0;      // smallest region considered
  int closing_radius_voxels = 1;
  // Where the boundary is put: kGrown keeps the grown region (where the one threshold chosen
  // crosses the blurred edge); kRadial finds the edge along rays from the region's centre
  // (border echo crest or half-level, volume/lesion_boundary.h).
  enum class Boundary { kGrown, kRadial };
  Boundary boundary = Boundary::kRadial;
  RadialBoundaryOptions radial;
  // Shell around the core where the surrounding tissue is measured (mm from the core).
  double shell_inner_mm = 2.0, shell_outer_mm = 6.0;
  // A seed in an empty part of the volume (no ultrasound there: the sweep did not image the
  // lesion) is a result, not an error: the segmentation comes back with imaged = false and an
  // empty mask. A pipeline that compounds every sweep keeps going and its report says so.
  bool not_imaged_ok = false;
  // Which voxels hold ultrasound (non-zero), on the volume's grid (compound --coverage): a voxel
  // imaged at grey 0 -- a cyst's fluid compounded with MEAN -- is then read as grey 1, the
  // darkest imaged level, and 0 keeps meaning "no ultrasound". Null: every 0 is not imaged.
  const io::ImageFile* coverage = nullptr;
  std::string coverage_path = "--coverage";  // named in the message when it is not on the grid
};

struct LesionSegmentation {
  bool imaged = true;                // false: the seed lies where the volume holds no ultrasound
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
  double surrounding_intensity = 0, threshold = 0;  // mean of the 2-6 mm shell; chosen threshold
  double stability = 0;              // relative volume change over +-delta at the threshold
  bool bright = true;
  bool touches_roi_boundary = false;
  double grown_volume_cm3 = 0;       // the region as grown (before the boundary refinement)
  // "threshold": the most stable region inside the ROI; "seed ball": every threshold's region
  // leaked out of the ROI (a lesion touching a neighbour as bright as itself), and the radial
  // boundary started from the voxels within seed_radius_mm of the seed (threshold: the seed's
  // level, stability 0).
  std::string grown_region = "threshold";
  RadialBoundary boundary;
  nlohmann::json to_json() const;
};

// Throws UsageError when the seed lies outside the volume or the ROI, or in an empty voxel
// (unless options.not_imaged_ok: then the result has imaged = false, no voxels); InputError
// when options.coverage is not on the volume's grid.
LesionSegmentation segment_lesion(const io::ImageFile& volume, const LesionSegmentationOptions& options);

// PNG of the three orthogonal slices through the centroid with the mask contour drawn.
void write_mpr_png(const std::string& path, const io::ImageFile& volume, const LesionSegmentation& seg,
                   const LesionSegmentationOptions& options, bool force);

}  // namespace robus::volume
