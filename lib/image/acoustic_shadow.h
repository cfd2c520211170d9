#pragma once
// Acoustic shadows in B-mode frames, measured from the image alone.
//
// Bone reflects almost all of the sound that reaches it: the image shows a bright echo at the
// bone surface and a sustained dark band from there to the bottom of the image, along the
// scan lines (beams). Beams are the radial lines of a curvilinear fan (estimated from the
// imaged area, see estimate_fan) or the columns of a linear image. Along each beam a sample is
// shadowed when
//   1. a strong reflector lies above it on the beam: a sample at least `bright_level`, and
//   2. from just below that reflector (at most `max_gap_px` samples below its last bright
//      sample) down to it, the beam's running mean (over `smoothing_px` samples) stays below
//      `dark_level`, in a dark run that
//   3. reaches the end of the beam (within the smoothing window) or is at least `min_run_px` long.
// Rule 3 tells bone shadows from fluid (gallbladder, vessels, cysts), which is dark too but ends
// at a bright back wall; rule 1 tells them from beams without contact, which have no echo at
// all. A pixel of the imaged area is shadowed when its beam (the nearest one) is shadowed at
// its distance along the beam. docs/rib-sweeps.md explains the choice and compares the measure
// with the simulator's geometric shadow truth (sim/bone_shadow.h).
#include <cstdint>
#include <vector>

namespace robus::image {

struct ShadowOptions {
  int bright_level = 150;     // grey level of a strong reflector (bone echo)
  int dark_level = 20;        // running mean below this is dark
  int smoothing_px = 7;       // running-mean window along each beam (samples of 1 px)
  int max_gap_px = 6;         // the dark run starts at most this far below the reflector
  int min_run_px = 40;        // a dark run not reaching the end of the beam must be this long
};

// The fan of a curvilinear image: beams are the rays from the apex (pixels, may lie above the
// image) between the two edge angles (rad from the image's +y axis, positive toward +x), from
// radius r_min to r_max (pixels). valid = false for a mask whose side edges do not converge (a
// linear probe's rectangle): its beams are the columns.
struct FanGeometry {
  bool valid = false;
  double apex_x = 0.0, apex_y = 0.0;
  double angle_min = 0.0, angle_max = 0.0;
  double r_min = 0.0, r_max = 0.0;
};

// From the imaged area (mask non-zero): straight-line fits of its left and right edges (the
// outer beams), intersected.
FanGeometry estimate_fan(const std::vector<std::uint8_t>& mask, int width, int height);

struct ShadowStats {
  long imaged_pixels = 0;    // pixels of the mask
  long shadow_pixels = 0;    // of those, shadowed
  double fraction() const { return imaged_pixels > 0 ? static_cast<double>(shadow_pixels) / imaged_pixels : 0.0; }
};

// `frame` and `mask` are height x width, row-major; mask non-zero = imaged (empty = all).
// `shadow` (optional) receives 255 for shadowed pixels, 0 elsewhere. `fan` from estimate_fan
// of the same mask (computed when null).
ShadowStats detect_acoustic_shadow(const std::uint8_t* frame, int width, int height,
                                   const std::vector<std::uint8_t>& mask, const ShadowOptions& options = {},
                                   std::vector<std::uint8_t>* shadow = nullptr, const FanGeometry* fan = nullptr);

// The 1-D rule along one beam: marks (255) the shadowed samples of `values`.
void shadowed_samples(const std::vector<float>& values, const ShadowOptions& options, std::vector<std::uint8_t>& out);

}  // namespace robus::image
