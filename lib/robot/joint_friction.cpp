#include "robot/joint_friction.h"

#include <cmath>
#include <cstring>

namespace robus::robot {

JointFrictionParameters JointFrictionParameters::panda_identified() {
  JointFrictionParameters p;
  p.model = JointFrictionModel::kGazSigmoid;
  p.phi1 << 0.54615, 0.87224, 0.64068, 1.2794, 0.83904, 0.30301, 0.56489;
  p.phi2 << 5.1181, 9.0657, 10.136, 5.5903, 8.3469, 17.133, 10.336;
  p.phi3 << 0.039533, 0.025882, -0.04607, 0.036194, 0.026226, -0.021047, 0.0035526;
  return p;
}

namespace {

double logistic(double x) { return 1.0 / (1.0 + std::exp(-x)); }

double gaz_sigmoid(double phi1, double phi2, double phi3, double dq) {
  return phi1 * logistic(phi2 * (dq + phi3)) - phi1 * logistic(phi2 * phi3);
}

double stribeck(const JointFrictionParameters& p, int i, double dq) {
  const double vs = p.stribeck_velocity_rad_per_s[i];
  const double ratio = vs > 0.0 ? dq / vs : 0.0;
  const double level = p.coulomb_Nm[i] + (p.static_Nm[i] - p.coulomb_Nm[i]) * std::exp(-ratio * ratio);
  const double sign = p.sign_smoothing_rad_per_s > 0.0 ? std::tanh(dq / p.sign_smoothing_rad_per_s)
                                                       : (dq > 0.0) - (dq < 0.0);
  return level * sign + p.viscous_Nms[i] * dq;
}

}  // namespace

JointVector joint_friction_torque(const JointFrictionParameters& p, const JointVector& dq) {
  JointVector tau = JointVector::Zero();
  for (int i = 0; i < 7; ++i) {
    switch (p.model) {
      case JointFrictionModel::kNone: break;
      case JointFrictionModel::kGazSigmoid: tau[i] = gaz_sigmoid(p.phi1[i], p.phi2[i], p.phi3[i], dq[i]); break;
      case JointFrictionModel::kStribeck: tau[i] = stribeck(p, i, dq[i]); break;
    }
  }
  return tau;
}

bool parse_joint_friction_model(const char* name, JointFrictionParameters& p) {
  if (std::strcmp(name, "none") == 0) {
    p.model = JointFrictionModel::kNone;
  } else if (std::strcmp(name, "panda_identified") == 0) {
    const double smoothing = p.sign_smoothing_rad_per_s;
    p = JointFrictionParameters::panda_identified();
    p.sign_smoothing_rad_per_s = smoothing;
  } else if (std::strcmp(name, "sigmoid") == 0) {
    p.model = JointFrictionModel::kGazSigmoid;
  } else if (std::strcmp(name, "stribeck") == 0) {
    p.model = JointFrictionModel::kStribeck;
  } else {
    return false;
  }
  return true;
}

const char* joint_friction_model_name(const JointFrictionParameters& p) {
  switch (p.model) {
    case JointFrictionModel::kNone: return "none";
    case JointFrictionModel::kGazSigmoid: return "sigmoid";
    case JointFrictionModel::kStribeck: return "stribeck";
  }
  return "none";
}

}  // namespace robus::robot
