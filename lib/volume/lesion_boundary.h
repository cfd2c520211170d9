#pragma once
// Where the boundary of a grown lesion region really lies, found along rays from its centre.
// A region grown by thresholding ends where the blurred edge crosses the one threshold chosen
// for the whole surface: on the outer flank of a bright border echo (the region comes out a
// millimetre too wide all round, +30 % in volume for a 20 mm lesion), or, where a thin dark
// cut crosses the lesion (a shadow line, a gap between sweeps), notched along it. Lesions are
// compact, so the edge is looked for where a radiologist's calipers go, along lines from the
// centre:
//  0. scout: the grown region can be a fraction of the lesion (a stable bright core, the part
//     on the seed's side of a cut), so neither its size nor its level says much about the
//     lesion's. The rays below from the seed out to the ROI's corners, with the median within
//     `seed_radius_mm` of the seed as the interior level and the median of the rest of the ROI
//     as the surroundings' (a lesion is small against its ROI), the first fall below the
//     half-level on each ray beyond half the seed radius: the scout's centroid and equivalent
//     radius R start the passes (without a usable scout, the grown region's);
//  1. `directions` rays (a Fibonacci sphere) from the centre; every ray samples the volume
//     (trilinear, empty voxels left out) every `step_mm`, and its profile is the mean over the
//     rays within `pooling_angle_deg` -- hundreds of voxels per sample, so speckle hardly
//     moves it, while a cut crossing a few rays is outvoted;
//  2. the interior level (median of the samples between 20 % and 60 % of the region's
//     equivalent radius R) and, per ray, the surroundings' level (median of its profile
//     2.5..6 mm beyond R: the tissue around a lesion differs from side to side); a ray left
//     with less than `min_contrast_fraction` of the overall contrast has no edge;
//  3. on each ray the edge is where the profile falls below the half-level between the two and
//     stays below for `below_mm`, searched beyond `min_radius_fraction` R (a dark speckle spot
//     or a cut near the centre is not the edge); of several such falls within R + 6 mm, the
//     strongest step (mean drop over `step_scale_mm` either side: a darker patch or a cut inside
//     the lesion, with lesion behind it, is a weaker step). A crest within `echo_search_mm`
//     inside that crossing, at least `border_echo_fraction` of the contrast above the interior,
//     is a border echo: a specular echo is centred on the interface that causes it, but the
//     slope of the step it rides on pulls its crest into the bright interior, so the edge is the
//     crest moved back by that pull (`correct_crest_pull_bright`; on the passes the pull of the
//     lesion's mean echo, `pull_by_mean_echo_bright`); otherwise the half-level
//     crossing less the half-level's bias measured on the rays with an echo
//     (`calibrate_half_level_bright`, when at least `calibrate_min_echo_share` of them have
//     one). A dark lesion's border echo (a cyst's wall) is brighter than the surroundings and
//     lies just beyond the crossing: the brightest local maximum within `crest_search_mm`
//     outside it, at least `border_echo_fraction` of the contrast above the surroundings, is
//     the edge (the half-level of a dark lesion lies 1-1.8 mm inside it: log compression of the
//     blurred edge);
//  4. shape prior: a ray whose edge lies beyond `leak_ratio` times the median radius ran
//     through a gap in the wall into a neighbour of the same polarity (the gallbladder next to
//     a dark lesion) and ends at its outermost dip below the half-level short of that;
//  5. the radii are median-filtered over the pooling cone (for a bright lesion over the rays on
//     a border echo, where the cone has any, else over the nearest echo rays,
//     `nearest_echoes_bright`) and the mask is every voxel within the
//     interpolated radius of its direction; then once more (`passes`) from its centroid.
// Rays on which no edge is found take their neighbours' radius; when more than half have none
// the grown region is kept (`applied` false).
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "io/image_file.h"

namespace robus::volume {

struct RadialBoundaryOptions {
  int directions = 400;               // rays from the centre
  double pooling_angle_deg = 20.0;    // a ray's profile: mean over the rays within this angle
  double step_mm = 0.25;              // sample spacing along the rays
  double min_radius_fraction = 0.4;   // edges are searched beyond this share of R
  double below_mm = 2.0;              // the profile stays below the half-level this long past the edge
  double step_scale_mm = 2.0;         // candidate edges compared by the mean drop over this either side
  double crest_search_mm = 3.0;       // a dark lesion's wall searched this far beyond the crossing
  // A bright lesion's border echo searched this far inside the crossing. The fall from a real
  // echo's crest to the half-level is 0.75-1.75 mm on the demo's volumes; a "crest" farther
  // inside is a bright speckle patch of the interior (docs/volume.md).
  double echo_search_mm = 2.0;
  double border_echo_fraction = 0.15; // crest above the interior, as a share of the contrast
  double min_contrast_fraction = 0.25;  // a ray whose surroundings leave less contrast has no edge
  // A border echo rides on the blurred step between interior and surroundings, whose slope pulls
  // its crest toward the step's higher side by contrast * sigma / (height * sqrt(2 pi)) (sigma,
  // the echo's width from its curvature; height above the step's midpoint): back to the interface.
  bool correct_crest_pull_bright = true;  // an echogenic lesion's crest (pulled inward)
  bool correct_crest_pull_dark = false;   // a dark lesion's wall (pulled outward)
  // On the passes, a bright lesion's crests are moved back by the pull of its mean border echo
  // (the echo rays' profiles aligned on their crests and averaged), not each by its own: one
  // ray's crest holds speckle, which makes its pull 0.05-0.1 mm too large. The step under the
  // mean echo is read echo_search_mm either side of its crest, not between the interior and the
  // surroundings' levels, which MAX compounding raises unequally (docs/volume.md).
  bool pull_by_mean_echo_bright = true;
  // A ray's radius is the median over its pooling cone; of the rays there on a border echo
  // only, when there are any (the half-level is the fallback of a cone without one).
  bool border_echo_first_bright = true;
  bool border_echo_first_dark = false;
  // A bright lesion's cone without a border echo takes the median of the nearest echo rays (as
  // many as a cone holds, when there are that many) instead of its half-level, whose bias
  // depends on the side of the lesion (the PSF is wider across the beam than along it).
  bool nearest_echoes_bright = true;
  // ... when at least this share of the rays with an edge are on an echo: 30-40 % on the
  // generated 8-15 mm echogenic lesions, 55-70 % on the demo's 20 mm metastasis, a few percent
  // of speckle "crests" on a plain step edge (4.5 % on ThinDarkCutInsideTheLesionIsBridged).
  double nearest_echoes_min_share = 0.2;
  // A ray without a border echo: its half-level crossing less the median distance from crossing
  // to crest on the rays with one (the half-level's bias in this volume).
  bool calibrate_half_level_bright = true;
  bool calibrate_half_level_dark = false;
  double calibrate_min_echo_share = 0.5;  // of the rays with an edge, on a border echo
  // Shape prior: a ray whose edge lies beyond this times the median radius ran through a gap in
  // the wall into a neighbour of the same polarity; it ends at its deepest dip short of that
  // (or the median radius). <= 1: off.
  double leak_ratio = 1.3;
  // The shape prior on the scout's rays too: a dark lesion's first fall runs through a thin wall
  // into an anechoic neighbour (without it the 25 mm cyst next to the gallbladder is +25 %); a
  // bright lesion's scout is left as it is (on the demo's soft-tissue sweep it moved the start
  // to a worse centre: -7.7 % against -3.7 %).
  bool limit_scout_leaks_bright = false;
  // A bright lesion's passes find its centre without the shape prior, and only the last pass
  // applies it. From a centre a few mm off (a lesion imaged unevenly: the demo's stereo
  // soft-tissue sweep, whose fans see its head side through the costal margin) the prior cuts
  // the far side, and the refined centre stays off: -33 % there with the prior on every pass,
  // +6.8 % with it on the last only (docs/volume.md).
  bool limit_bright_leaks_last_pass_only = true;
  int passes = 2;                     // after the scout: from its centre, then from the refined one
  double seed_radius_mm = 3.0;        // the scout's interior level: voxels this close to the seed
};

struct RadialBoundary {
  std::string method = "grown";  // "radial" once refine_boundary_radially ran
  bool applied = false;
  Eigen::Vector3d centre_mm = Eigen::Vector3d::Zero();
  double inside_level = 0, outside_level = 0;
  int rays = 0, rays_border_echo = 0, rays_without_edge = 0;
  int rays_limited = 0;  // edges beyond the shape prior (leak_ratio), ended short of it
  double mean_radius_mm = 0, min_radius_mm = 0, max_radius_mm = 0;
  nlohmann::json to_json() const;
};

// `volume`: the ROI volume (0 = no ultrasound); `bright`: the lesion is the brighter side;
// `box`: voxel index box (inclusive) the mask may occupy; `seed_mm`: the point in the lesion;
// `mask` (1 = lesion, on the volume's grid) is the grown region on entry and the refined one on
// return when `applied`.
RadialBoundary refine_boundary_radially(const io::ImageFile& volume, bool bright, const std::array<int, 6>& box,
                                        const Eigen::Vector3d& seed_mm, std::vector<std::uint8_t>* mask,
                                        const RadialBoundaryOptions& options = {});

}  // namespace robus::volume
