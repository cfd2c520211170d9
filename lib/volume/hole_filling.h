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

}  // namespace robus::volume
