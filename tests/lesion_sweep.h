#pragma once
// Generated lesions for the tests (fixed seeds): the digital phantom with one lesion of a chosen
// kind and diameter in its liver (or another organ), the B-mode simulator's single frames through
// the lesion's centre, and sweeps over it (transverse, freehand-like) compounded with the library.
//
// Frames: phantom frame in metres (sim/phantom.h); the compounded volume in millimetres, as
// compound writes it (phantom frame, axes aligned with it).
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "io/image_file.h"
#include "sim/bmode.h"
#include "sim/expert.h"
#include "sim/lesion_list.h"
#include "sim/phantom.h"
#include "volume/compounding.h"
#include "volume/shadow_mask.h"

namespace robus::test {

// Where the probe stands (skin position x, z, m) and how deep below its face the lesion's
// centre lies on the centre beam (m). The default: the centre at (37, 88, 22) mm in the liver,
// at the costal margin: rib shadows cross the far half of a transverse sweep over it.
struct LesionPlacement {
  double x_m = 0.068, z_m = 0.020, depth_m = 0.070;
  std::string organ = "liver";
};

// The transverse probe pose over the placement, `dz_m` along z (the elevation axis) from it.
inline Eigen::Isometry3d probe_over(const sim::Phantom& ph, const LesionPlacement& at, double dz_m = 0.0) {
  return sim::probe_pose_on_skin(ph, at.x_m, at.z_m + dz_m, "transverse", 0.0, 0.0, 0.006);
}

// A phantom whose only lesion is one of `kind`, `diameter_m`, its centre on the centre beam of
// probe_over(placement) at depth_m (in the image plane).
inline sim::Phantom phantom_with_lesion(const std::string& kind, double diameter_m, const LesionPlacement& at,
                                        Eigen::Vector3d* centre_m) {
  const sim::Phantom plain;
  *centre_m = probe_over(plain, at) * Eigen::Vector3d(0.0, 0.0, -at.depth_m);
  sim::Lesion l;
  l.name = kind;
  l.kind = kind;
  l.organ = at.organ;
  sim::lesion_tissue(kind, &l.tissue);
  l.center = *centre_m;
  l.diameter = diameter_m;
  sim::PhantomOptions o;
  o.lesions = std::vector<sim::Lesion>{l};
  return sim::Phantom(o);
}

// pixel (col, row) -> phantom frame (mm) for a frame at `pose`.
inline Eigen::Matrix4d image_to_reference_mm(const sim::BModeSimulator& sim, const Eigen::Isometry3d& pose) {
  Eigen::Matrix4d pixel = Eigen::Matrix4d::Identity();
  pixel(0, 0) = sim.spacing_x_m();
  pixel(1, 1) = sim.spacing_y_m();
  Eigen::Matrix4d mm = Eigen::Matrix4d::Identity();
  mm.topLeftCorner<3, 3>() *= 1000.0;
  return mm * pose.matrix() * sim.image_to_probe() * pixel;
}

// Probe poses of a transverse sweep over the placement: every `step_m` along z over
// +-half_length_m.
inline std::vector<Eigen::Isometry3d> transverse_sweep_poses(const sim::Phantom& ph, const LesionPlacement& at,
                                                             double half_length_m, double step_m) {
  const int n = static_cast<int>(std::lround(2.0 * half_length_m / step_m)) + 1;
  std::vector<Eigen::Isometry3d> poses;
  for (int k = 0; k < n; ++k) poses.push_back(probe_over(ph, at, -half_length_m + k * step_m));
  return poses;
}

// Probe poses of a freehand-like pass over the placement (seeded): along z over
// +-half_length_m with irregular steps (0.2 to 0.8 mm), the skin position wandering across
// (+-3 mm in x) and the probe rocked and tilted (tilts t and b wandering within +-12 degrees).
inline std::vector<Eigen::Isometry3d> freehand_sweep_poses(const sim::Phantom& ph, const LesionPlacement& at,
                                                           double half_length_m, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> step(0.0002, 0.0008), wander(-1.0, 1.0);
  const double max_tilt = 12.0 * M_PI / 180.0;
  double dx = 0, tilt_t = 0, tilt_b = 0;
  std::vector<Eigen::Isometry3d> poses;
  for (double dz = -half_length_m; dz <= half_length_m; dz += step(rng)) {
    dx = std::clamp(dx + 0.0003 * wander(rng), -0.003, 0.003);
    tilt_t = std::clamp(tilt_t + 0.01 * wander(rng), -max_tilt, max_tilt);
    tilt_b = std::clamp(tilt_b + 0.01 * wander(rng), -max_tilt, max_tilt);
    poses.push_back(sim::probe_pose_on_skin(ph, at.x_m + dx, at.z_m + dz, "transverse", tilt_t, tilt_b, 0.006));
  }
  return poses;
}

// Simulated frames at `poses` compounded (linear, `compounding`, the fan as mask, 0.5 mm) into
// the box of +-box_half_mm around the lesion's centre, each frame's acoustic shadows left out
// (as compound --mask auto); the demo's compounding without hole filling. `coverage`, when
// given: which voxels hold ultrasound (compound --coverage), on the volume's grid.
inline io::ImageFile compound_sweep(const sim::Phantom& ph, const std::vector<Eigen::Isometry3d>& poses,
                                    const Eigen::Vector3d& centre_m, volume::Compounding compounding, double box_half_mm,
                                    std::uint64_t seed, io::ImageFile* coverage = nullptr) {
  sim::BModeSimulator sim(ph, sim::ProbeGeometry{}, seed);
  const int n = static_cast<int>(poses.size());
  std::vector<cv::Mat> images(static_cast<std::size_t>(n));
  std::vector<volume::FrameToInsert> frames;
  for (int k = 0; k < n; ++k) {
    const Eigen::Isometry3d& pose = poses[static_cast<std::size_t>(k)];
    sim.render(pose, static_cast<std::uint64_t>(k), images[static_cast<std::size_t>(k)]);
    volume::FrameToInsert f;
    f.pixels = images[static_cast<std::size_t>(k)].ptr<std::uint8_t>();
    f.image_to_reference = image_to_reference_mm(sim, pose);
    frames.push_back(f);
  }
  const int w = sim.geometry().width_px, h = sim.geometry().height_px;
  const std::vector<std::uint8_t> fan(sim.fan_mask().datastart, sim.fan_mask().dataend);
  const volume::ShadowDetector shadows(fan, w, h, 1000.0 * sim.spacing_x_m());
  std::vector<std::uint8_t> masks(static_cast<std::size_t>(w) * h * frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    frames[k].pixel_mask = masks.data() + k * static_cast<std::size_t>(w) * h;
    shadows.mask_frame(frames[k].pixels, masks.data() + k * static_cast<std::size_t>(w) * h);
  }
  volume::CompoundOptions co;
  co.interpolation = volume::Interpolation::kLinear;
  co.compounding = compounding;
  co.pixel_mask = fan;
  const Eigen::Vector3d lo = 1000.0 * centre_m - Eigen::Vector3d::Constant(box_half_mm);
  const int size = static_cast<int>(std::lround(2.0 * box_half_mm / 0.5)) + 1;
  co.origin_mm = lo;
  co.size = std::array<int, 3>{size, size, size};
  volume::Volume v = volume::output_geometry(frames, w, h, co);
  volume::insert_frames(&v, frames, w, h, co);
  io::ImageFile out;
  out.size = v.size;
  out.spacing = v.spacing;
  out.origin = v.origin;
  if (coverage) {
    *coverage = out;
    coverage->voxels = volume::coverage_mask(v);
  }
  out.voxels = std::move(v.voxels);
  return out;
}

}  // namespace robus::test
