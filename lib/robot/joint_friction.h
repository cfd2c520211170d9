#pragma once
// Velocity-dependent joint friction of a 7-DOF arm: the torque tau_f(dq) a joint's motor must
// add to move at dq (friction resists it with -tau_f). Used by the simulated plant (what the arm
// really has) and by the controller's friction feed-forward (what it believes the arm has).
//
// Two models, per joint i:
//  - the identified sigmoid of Gaz, Cognetti, Oliva, Robuffo Giordano and De Luca ("Dynamic
//    identification of the Franka Emika Panda robot with retrieval of feasible parameters using
//    penalty-based optimization", IEEE RA-L 2019), zero at rest:
//      tau_f = phi1 / (1 + exp(-phi2 (dq + phi3))) - phi1 / (1 + exp(-phi2 phi3))
//    phi1 (N m) the amplitude (about +-phi1/2 at speed), phi2 (s/rad) the steepness, phi3 (rad/s)
//    the offset of its centre;
//  - Coulomb + viscous + Stribeck:
//      tau_f = (F_c + (F_s - F_c) exp(-(dq / v_s)^2)) sign(dq) + F_v dq
//    F_c the Coulomb level, F_s >= F_c the static (breakaway) level (N m), v_s the Stribeck
//    velocity (rad/s), F_v the viscous coefficient (N m s/rad). sign(dq) is smoothed over
//    `sign_smoothing_rad_per_s` (tanh) so that a feed-forward does not chatter at rest.
#include <Eigen/Core>

namespace robus::robot {

using JointVector = Eigen::Matrix<double, 7, 1>;

enum class JointFrictionModel { kNone, kGazSigmoid, kStribeck };

struct JointFrictionParameters {
  JointFrictionModel model = JointFrictionModel::kNone;
  // Sigmoid (Gaz et al.).
  JointVector phi1 = JointVector::Zero(), phi2 = JointVector::Zero(), phi3 = JointVector::Zero();
  // Coulomb + viscous + Stribeck.
  JointVector coulomb_Nm = JointVector::Zero(), static_Nm = JointVector::Zero();
  JointVector stribeck_velocity_rad_per_s = JointVector::Constant(0.05), viscous_Nms = JointVector::Zero();
  double sign_smoothing_rad_per_s = 0.002;

  // The Panda's identified sigmoid (Gaz et al. 2019, the values of their published dynamic
  // model): amplitudes 0.30 to 1.28 N m.
  static JointFrictionParameters panda_identified();
};

// tau_f(dq) per joint (N m); zero for kNone.
JointVector joint_friction_torque(const JointFrictionParameters& parameters, const JointVector& dq);

// "none", "panda_identified" (the sigmoid with Gaz et al.'s values), "sigmoid" (the sigmoid,
// values given), "stribeck". False for another name.
bool parse_joint_friction_model(const char* name, JointFrictionParameters& parameters);
const char* joint_friction_model_name(const JointFrictionParameters& parameters);

}  // namespace robus::robot
