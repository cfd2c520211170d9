#pragma once
// Hole filling of a compounded volume: voxels no pixel reached (accumulation 0) get a value
// from known voxels around them. Two kernels, after the ones PLUS offers:
//  - stick: along each of the 13 lines through the voxel (3 axes, 6 face and 4 space
//    diagonals) find the nearest known voxel on both sides within `stick_length_limit`;
//    the value is the distance-weighted interpolation between the two ends, and the
//    `number_of_sticks_to_use` shortest sticks are averaged. Good for the gaps between sweeps.
//  - gaussian: Gaussian-weighted mean of the known voxels of a size^3 neighbourhood, used when
//    their share of the kernel weight is at least `minimum_known_ratio`.
// Only original voxels are read, so the result is independent of the number of threads.
#include <string>
#include <vector>

#include "volume/compounding.h"

namespace robus::volume {

enum class HoleKernel { kStick, kGaussian };

struct HoleFillingOptions {
  HoleKernel kernel = HoleKernel::kStick;
  int stick_length_limit = 9;      // voxels, total length of a stick
  int number_of_sticks_to_use = 1;
  int size = 3;                    // gaussian: cube side (odd, voxels)
  double stdev = 0.6667;           // gaussian sigma (voxels)
  double minimum_known_ratio = 0.5;
  int threads = 1;
};

struct HoleFillingResult {
  std::size_t holes_before = 0;
  std::size_t holes_filled = 0;
};

// Fills in place; filled voxels get accumulation 1 (known but not measured).
HoleFillingResult fill_holes(Volume* volume, const HoleFillingOptions& options);

bool parse_hole_kernel(const std::string& name, HoleKernel* kernel);  // "stick", "gaussian" (any case)

// PLUS's hole filling (its HoleFilling/HoleFillingElement list), rule for rule, so that a PLUS
// configuration with FillHoles ON gives PLUS's volume. Every empty voxel (accumulation 0) tries
// the kernels in order and takes the first that succeeds; all read only the unfilled volume.
//  - STICK: along 13 directions, the first known voxel forward at step f <= L - 1 and then
//    backward at step b <= L - 1 - f (L = StickLengthLimit, a border ends the search); a stick's
//    value is (b + 1)/(f + b + 1) of the forward end plus the rest of the backward one, truncated
//    to a grey level, its score 1 / ((f + b + 1) |direction|); the sticks of the best score
//    (all of them when tied), then of the next, until NumberOfSticksToUse are in, are averaged
//    weighted by score and truncated.
//  - GAUSSIAN, GAUSSIAN_ACCUMULATION (weights times accumulation), DISTANCE_WEIGHT_INVERSE:
//    weighted mean of the known voxels of the Size^3 cube (float weights as PLUS computes them),
//    when more than MinimumKnownVoxelsRatio of the cube is known; truncated.
//  - NEAREST_NEIGHBOR: the mean of the known voxels of the smallest cube (half-sizes 1 ..
//    (Size-1)/2) that has any, under the same ratio test against the Size^3 cube; truncated.
// A voxel no kernel fills stays 0. Filled voxels get accumulation 1 (known but not measured).
struct PlusHoleKernel {
  enum class Type { kStick, kGaussian, kGaussianAccumulation, kNearestNeighbor, kDistanceWeightInverse };
  Type type = Type::kStick;
  int size = 3;
  float stdev = 0.6667f;
  float minimum_known_ratio = 0.5f;
  int stick_length_limit = 9;
  int number_of_sticks_to_use = 1;
};
HoleFillingResult fill_holes_plus(Volume* volume, const std::vector<PlusHoleKernel>& kernels, int threads = 1);

}  // namespace robus::volume
