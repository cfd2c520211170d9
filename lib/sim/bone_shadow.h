#pragma once
// The geometric truth of acoustic shadows in the simulated B-mode frames: which pixels of a
// frame lie beneath bone (rib, sternum, spine) along their own beam. It follows the
// simulator's geometry (sim/bmode.h): beams fan out from the curvilinear array's virtual apex;
// a beam whose element is not in acoustic contact forms no image (and so no shadow). Used to
// check the image-based shadow measure (image/acoustic_shadow.h).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "sim/bmode.h"
#include "sim/phantom.h"

namespace robus::sim {

struct BoneShadowOptions {
  int angles = 320;                 // beam directions sampled across the field of view
  double step_m = 0.0005;           // march step along each beam
  double below_surface_m = 0.001;   // the bone's surface echo: shadow starts this far beneath it
};

struct BoneShadowTruth {
  std::vector<std::uint8_t> shadow;  // height x width, 255 = beneath bone along its beam
  std::vector<std::uint8_t> fan;     // 255 = in the fan of a beam in contact
};

// `image_to_probe` and `spacing_m` as in the session (BModeSimulator::image_to_probe()).
BoneShadowTruth bone_shadow_truth(const Phantom& phantom, const ProbeGeometry& geometry,
                                  const Eigen::Isometry3d& probe_pose, const Eigen::Matrix4d& image_to_probe,
                                  double spacing_m, int width, int height, const BoneShadowOptions& options = {});

}  // namespace robus::sim
