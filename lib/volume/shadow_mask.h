#pragma once
// Acoustic shadows in B-mode frames, found along the scan lines so that compounding can leave
// them out. Behind a rib, a bone or a gas pocket (and under the part of the face that lost
// contact) a beam carries no echo: the image is black from there to the end of the beam, with
// a dim penumbra on the neighbouring beams (the lateral point-spread function mixes them).
// Such pixels say nothing about the tissue they are mapped onto; pasted into a volume they are
// dark planar stripes (one per frame) that cut through whatever lies behind the bone, and hole
// filling spreads the penumbra's grey into the shadowed gaps. Leaving them out keeps only what
// was seen; the gaps are filled from seen voxels or stay empty.
//
// The scan lines are found from the footprint mask: the straight left and right edges of a
// curvilinear fan meet at its virtual apex (beams are rays from there); parallel edges mean a
// linear array (beams are image columns). Along every beam the frame is sampled at one-pixel
// steps; a sample is dark when the mean over the next `window_mm` is below `dark_fraction` of
// the frame's tissue level (the median of its non-zero footprint pixels). A beam's shadow is
// its trailing run of dark samples -- it must reach the end of the beam, so an anechoic cyst
// or vessel with tissue behind it is not a shadow -- when that run is at least
// `min_length_mm` long; it starts at the run's first sample that is dark itself. Each shadow is
// widened across the beams by `margin_mm` at every depth (the penumbra).
// Limitation: an anechoic structure that reaches the bottom of the image looks the same as a
// shadow along the beam and is left out too.
#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace robus::volume {

struct ShadowOptions {
  double dark_fraction = 0.3;  // of the frame's tissue level (median of its non-zero footprint pixels)
  double window_mm = 3.0;      // look-ahead along the beam for the darkness test
  double min_length_mm = 5.0;  // shortest shadow (trailing dark run of a beam)
  double margin_mm = 1.5;      // widening across the beams (penumbra)
};

// Scan-line geometry of the footprint, in pixels.
struct BeamGeometry {
  bool fan = false;                     // rays from `apex`; else parallel columns (beams toward +row)
  Eigen::Vector2d apex = Eigen::Vector2d::Zero();  // (column, row), fan only
  Eigen::Vector2d axis{0.0, 1.0};       // fan: unit direction from the apex to the footprint's centre
  double angle_min = 0, angle_max = 0;  // fan: beam angles from `axis` (rad)
  double radius_min = 0, radius_max = 0;  // fan: distance from the apex of the footprint's pixels
  int column_min = 0, column_max = -1;  // linear: footprint columns
  int row_min = 0, row_max = -1;        // rows of the footprint
};

// Fits the geometry to the footprint's left and right edges (rows between 30 % and 70 % of its
// height). Throws RuntimeFailure when the mask has too few rows to tell.
BeamGeometry beam_geometry_from_footprint(const std::vector<std::uint8_t>& footprint, int width, int height);

class ShadowDetector {
 public:
  // `footprint`: height x width, non-zero = pixels of the probe's image; `pixel_mm`: pixel size.
  ShadowDetector(const std::vector<std::uint8_t>& footprint, int width, int height, double pixel_mm,
                 const ShadowOptions& options = {});
  const BeamGeometry& geometry() const { return geometry_; }
  int beams() const { return static_cast<int>(beams_.size()); }
  // Writes the footprint without the frame's shadows to `mask` (width * height bytes, 1 =
  // insert) and returns the number of footprint pixels left out.
  std::size_t mask_frame(const std::uint8_t* frame, std::uint8_t* mask) const;

 private:
  struct Beam {
    std::vector<std::int32_t> samples;  // pixel index of each sample along the beam (nearest pixel)
    double position = 0;                // angle (fan, rad) or column (linear)
  };
  BeamGeometry geometry_;
  ShadowOptions options_;
  int width_, height_;
  double pixel_mm_;
  std::vector<std::uint8_t> footprint_;
  std::vector<Beam> beams_;
  std::vector<std::int32_t> pixel_beam_, pixel_sample_;  // nearest beam and sample of each footprint pixel
  std::vector<int> reach_;  // beams either side within margin_mm, per sample (depth)
};

}  // namespace robus::volume
