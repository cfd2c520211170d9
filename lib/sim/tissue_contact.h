#pragma once
// Contact between the ultrasound probe face and the phantom's skin: the wrench the tissue
// applies to the probe, from the probe pose and its motion. Equations: docs/tissue-contact.md.
//
// - Normal force: the face is sampled by a grid of points; each point below the undeformed
//   skin by delta_i pushes back along the local skin normal with k(x, z) / N * delta_i plus
//   damping c * d(delta_i)/dt (never pulling: no adhesion).
// - Tangential force: an elasto-plastic "bristle" anchored on the skin. The elastomer that has
//   deformed around the probe holds it with a spring k_t(delta) * e_t (e_t the tangential
//   displacement from the anchor) plus gel viscosity c_t * v_t; when the spring force exceeds
//   the breakaway force mu * N + kappa * delta^2 the anchor slides. The delta^2 term is the
//   effect behind the paper's force modulation: pressing hard makes the skin an obstacle to
//   sliding, pressing lightly lets the probe glide on the gel.
//
// The model is stateful (anchor, previous indentations) and step() allocates nothing, so the
// 1 kHz arm simulation can call it every cycle.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>

#include "sim/phantom.h"

namespace robus::sim {

struct TissueContactOptions {
  // Probe face in the probe frame (x along the array, y elevation, z toward the tail):
  // a cylindrical patch of radius face_radius_m (curvilinear face) about the y axis.
  double face_length_m = 0.055;     // along x (array)
  double face_width_m = 0.015;      // along y (elevation)
  double face_radius_m = 0.045;     // curvature of the face (0 = flat)
  double damping_N_s_per_m = 40.0;  // normal damping of the whole face
  double gel_friction = 0.05;       // mu of gel on skin
  double plough_N_per_m2 = 12000.0; // kappa: breakaway grows with indentation squared
  double tangential_stiffness_N_per_m = 800.0;        // k_t at zero indentation
  double tangential_stiffness_growth_N_per_m2 = 40000.0;  // dk_t / d(delta)
  double tangential_damping_N_s_per_m = 6.0;          // gel viscosity
};

// Sample grid on the face.
inline constexpr int kFaceSamplesX = 9;
inline constexpr int kFaceSamplesY = 3;
inline constexpr int kFaceSamples = kFaceSamplesX * kFaceSamplesY;

struct ContactState {
  bool in_contact = false;
  double contact_fraction = 0.0;        // share of face samples below the skin
  double indentation_m = 0.0;           // mean indentation over contacting samples
  double max_indentation_m = 0.0;
  double normal_force_N = 0.0;          // magnitude of the normal part
  double breakaway_N = 0.0;             // current tangential breakaway force
  bool slipping = false;
  Eigen::Vector3d contact_normal = Eigen::Vector3d::UnitY();  // mean skin normal under the face
  Eigen::Vector3d force_on_probe = Eigen::Vector3d::Zero();   // N, phantom frame
  Eigen::Vector3d torque_on_probe = Eigen::Vector3d::Zero();  // N m about the face centre, phantom frame
  Eigen::Vector3d anchor = Eigen::Vector3d::Zero();           // bristle anchor on the skin
  double stiffness_N_per_m = 0.0;       // k(x, z) under the face centre
};

class TissueContact {
 public:
  explicit TissueContact(const Phantom& phantom, const TissueContactOptions& options = {});

  // Advance by dt (s) to the new probe pose (probe frame -> phantom frame). The first call
  // after reset() has no velocity. Returns the state after the step.
  const ContactState& step(const Eigen::Isometry3d& probe_pose, double dt);
  const ContactState& state() const { return state_; }
  void reset();

  // Probe-frame positions of the face samples.
  const std::array<Eigen::Vector3d, kFaceSamples>& face_samples() const { return face_; }
  const TissueContactOptions& options() const { return o_; }

  // Indentation of the face centre needed for a normal force F at (x, z) on a flat patch:
  // F / k(x, z). (The curved face gives slightly more; callers refine with step().)
  double indentation_for_force(double x, double z, double force_N) const;

 private:
  const Phantom& phantom_;
  TissueContactOptions o_;
  std::array<Eigen::Vector3d, kFaceSamples> face_;
  std::array<double, kFaceSamples> prev_delta_{};
  bool has_prev_ = false;
  bool anchored_ = false;
  Eigen::Vector3d prev_centroid_ = Eigen::Vector3d::Zero();  // face centre at the previous step
  ContactState state_;
};

}  // namespace robus::sim
