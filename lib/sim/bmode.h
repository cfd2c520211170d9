#pragma once
// A fast B-mode ultrasound simulator for the digital abdominal phantom (sim/phantom.h).
//
// Probe frame (the paper's convention), metres:
//   origin  centre of the transducer face
//   z_p     n, the transducer normal, from the face toward the tail (out of the skin); the
//           beams travel toward -z_p
//   y_p     b, the binormal, along the short axis of the face (elevation)
//   x_p     t = b x n, along the long axis of the face (the array; the image's lateral axis)
// A probe pose is an Eigen::Isometry3d mapping probe-frame points to phantom-frame points.
//
// Curvilinear array: a virtual apex at (0, 0, +radius) behind the face, elements on the arc of
// that radius spanning the field of view (element k at angle theta_k has position
// apex + radius * (sin theta_k, 0, -cos theta_k); the centre element is the face centre), each
// beam travelling outward from its element to radius + depth from the apex.
//
// Image formation per beam: march the beam in depth samples; backscatter = echogenicity x
// speckle (a deterministic Rayleigh-distributed function of the phantom-frame position at the
// tissue's speckle scale); specular echoes where the tissue changes along the beam; a bright
// reflection and strong transmission loss at bone (acoustic shadow); attenuation accumulated
// through the tissues traversed, partly compensated by a fixed TGC; a Gaussian system PSF on
// the complex echo; electronic noise seeded by (seed, frame index); light incoherent
// smoothing; log compression and a gamma display curve to 8 bits; scan conversion by a
// precomputed lookup table into a Cartesian image with square pixels. See docs/bmode.md.
//
// Acoustic contact: a beam is formed only if its element lies at or below the skin (within
// ProbeGeometry::contact_tolerance_m of gel above it); other beams are black.
#include <opencv2/core.hpp>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <vector>

#include "sim/phantom.h"

namespace robus::sim {

// Geometry of the curvilinear probe and of the output image.
struct ProbeGeometry {
  double radius_m = 0.045;       // radius of curvature of the face (apex to element), m
  double fov_rad = 1.0471975511965976;  // angular field of view of the fan (60 deg), rad
  double depth_m = 0.15;         // imaging depth along each beam, measured from the face, m
  int width_px = 256;            // output image width (columns, along +x_p)
  int height_px = 256;           // output image height (rows, along -z_p)
  double frequency_mhz = 3.5;    // centre frequency, MHz (scales the attenuation)
  double elevation_m = 0.015;    // short-axis (y_p) length of the face, m (footprint only:
                                 // the image is the y_p = 0 plane, no slice thickness)
  int beams = 160;               // scan lines across the field of view
  int samples_per_beam = 320;    // depth samples per scan line
  double contact_tolerance_m = 0.0005;  // gel layer: an element this far above the skin
                                        // still couples
  // Chord of the face between the outer elements, m (derived).
  double face_width_m() const;
};

// Acoustic and display parameters (the defaults give a plausible abdominal preset).
struct BModeParameters {
  double dynamic_range_db = 45.0;   // log compression: this many dB below white map to black
  double gray_map_gamma = 1.3;      // display curve on the log-compressed value v in 0..1:
                                    // gray = 255 v^gamma (1 = plain log compression)
  double gain_db = -26.0;           // added before compression; 0 dB = echogenicity 1 speckle
  double tgc_db_per_cm_mhz = 0.62;  // fixed TGC slope (two-way gain 2 * tgc * f * distance)
  double specular_gain = 3.0;       // border echo amplitude per unit echogenicity jump
  double bone_reflection = 6.0;     // amplitude of the echo at a soft-tissue/bone interface
  double bone_transmission_db = -30.0;  // one-off loss entering bone (plus bone attenuation)
  double noise_db = -23.0;          // electronic noise amplitude (Rayleigh mean), dB
  // System point-spread function (Gaussian standard deviations, m), applied to the complex
  // echo: axially along each beam, laterally across beams (the lateral width in beams is
  // capped at the filter's +-4 beams, so the near field is sharper).
  double psf_axial_m = 0.00045;
  double psf_lateral_m = 0.0012;
  // Point targets (set_point_targets): out-of-plane (elevation) beam width, m.
  double psf_elevation_m = 0.0015;
};

// The simulated probe's image calibration: the (isotropic) pixel spacing and the image-to-probe
// transform, (col * spacing, row * spacing, 0, 1) -> probe frame (m). What a receiver of its
// frames over OpenIGTLink (execute-scan --images against arm-sim) places them with.
struct ProbeImageCalibration {
  double spacing_m = 0.0;
  Eigen::Matrix4d image_to_probe = Eigen::Matrix4d::Identity();
};
ProbeImageCalibration probe_image_calibration(const ProbeGeometry& geometry);

class BModeSimulator {
 public:
  // Keeps a reference to `phantom`, which must outlive the simulator.
  explicit BModeSimulator(const Phantom& phantom, const ProbeGeometry& geometry = {},
                          std::uint64_t seed = 1, const BModeParameters& params = {});

  // Renders one frame (CV_8UC1, height_px x width_px) for the probe at `probe_pose` (probe
  // frame -> phantom frame). `out` is (re)allocated only when its size or type differs; the
  // per-frame path does no heap allocation. The same seed, pose and frame index give a
  // byte-identical image; `frame_index` only seeds the electronic noise.
  void render(const Eigen::Isometry3d& probe_pose, std::uint64_t frame_index, cv::Mat& out);

  // Fraction of the beams whose element is in acoustic contact with the skin, 0..1.
  double contact_fraction(const Eigen::Isometry3d& probe_pose) const;

  // Image calibration: maps (col * spacing_x_m(), row * spacing_y_m(), 0, 1), the centre of
  // pixel (col, row) in metres, to the probe frame: columns run along +x_p, rows along -z_p,
  // the image normal is +y_p; row 0 is the top of the fan (the outer elements), and the centre
  // column (width_px - 1) / 2 lies on x_p = 0. A rigid transform (no scaling).
  const Eigen::Matrix4d& image_to_probe() const { return image_to_probe_; }
  double spacing_x_m() const { return spacing_; }
  double spacing_y_m() const { return spacing_; }
  // 255 inside the fan, 0 outside (CV_8UC1, height_px x width_px).
  const cv::Mat& fan_mask() const { return fan_mask_; }

  const ProbeGeometry& geometry() const { return g_; }
  const BModeParameters& parameters() const { return p_; }
  std::uint64_t seed() const { return seed_; }

  // Strong point scatterers in the phantom frame (like the wires of a calibration phantom),
  // added to every subsequent frame (imaged through the system PSF, attenuated like the
  // tissue around them, fading out of plane with psf_elevation_m); `amplitude` is relative
  // to echogenicity 1. Used to verify image_to_probe(). An empty list clears them.
  void set_point_targets(const std::vector<Eigen::Vector3d>& targets, double amplitude = 30.0);

 private:
  struct LutEntry {
    std::uint32_t pixel;  // offset in the output image
    std::uint32_t index;  // beam * samples + sample of the top-left neighbour
    float wb, ws;         // bilinear weights along beams and along samples
  };

  bool element_in_contact(const Eigen::Vector3d& element_world) const;
  // Phase 1: the complex echo of beam `beam` (before the PSF) into re_/im_; false without contact.
  bool form_beam(int beam, const Eigen::Isometry3d& pose);
  // Phase 2: lateral and axial PSF, noise and envelope detection (intensity) of one beam.
  void detect_beam(int beam, std::uint64_t frame_index);
  // Phase 3: incoherent smoothing, log compression and gray map of one beam.
  void compress_beam(int beam);
  // Complex speckle (unit mean amplitude) at phantom-frame position p for a tissue.
  void speckle(const Eigen::Vector3d& p, int tissue, float& re, float& im) const;

  const Phantom& phantom_;
  ProbeGeometry g_;
  BModeParameters p_;
  std::uint64_t seed_;

  double spacing_ = 0.0;
  double dr_ = 0.0;  // sample spacing along a beam, m
  Eigen::Matrix4d image_to_probe_ = Eigen::Matrix4d::Identity();
  cv::Mat fan_mask_;
  std::vector<LutEntry> lut_;
  std::vector<Eigen::Vector3d> element_probe_, direction_probe_;  // per beam
  std::vector<float> tgc_;                                         // per sample, amplitude
  std::vector<float> gauss_;                                       // speckle lattice values
  // Per-tissue tables.
  float echo_[static_cast<int>(Tissue::kCount)];
  float step_[static_cast<int>(Tissue::kCount)];   // amplitude transmission per sample
  float inv_scale_[static_cast<int>(Tissue::kCount)];
  bool bone_[static_cast<int>(Tissue::kCount)];
  std::vector<Eigen::Vector3d> targets_;
  double target_amplitude_ = 0.0;
  // Per-frame scratch (sized once).
  static constexpr int kLateralTaps = 4;  // PSF half-width in beams
  static constexpr int kAxialTaps = 2;    // PSF half-width in samples
  std::vector<float> lateral_w_;  // (2 * kLateralTaps + 1) x samples, per depth
  float axial_w_[2 * kAxialTaps + 1];
  std::vector<float> gray_map_;   // 4096 entries over v = 0..1
  // Per-frame scratch (sized once).
  std::vector<float> re_, im_;          // beams * samples, complex echo before the PSF
  std::vector<std::uint8_t> contact_;   // per beam
  std::vector<float> inten_;            // beams * samples, detected intensity
  std::vector<float> gray_;             // beams * samples, log-compressed 0..255
  std::vector<std::uint8_t> tissue_;    // samples of the current beam
  std::vector<float> extra_;            // point-target echoes of the current beam
  std::vector<float> tre_, tim_;        // one beam after the lateral PSF
};

}  // namespace robus::sim
