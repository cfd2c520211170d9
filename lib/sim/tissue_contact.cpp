#include "sim/tissue_contact.h"

#include <algorithm>
#include <cmath>

namespace robus::sim {

TissueContact::TissueContact(const Phantom& phantom, const TissueContactOptions& options)
    : phantom_(phantom), o_(options) {
  for (int i = 0; i < kFaceSamplesX; ++i) {
    const double s = (static_cast<double>(i) / (kFaceSamplesX - 1) - 0.5) * o_.face_length_m;
    for (int j = 0; j < kFaceSamplesY; ++j) {
      const double y = (static_cast<double>(j) / (kFaceSamplesY - 1) - 0.5) * o_.face_width_m;
      double x = s, z = 0.0;
      if (o_.face_radius_m > 0.0) {
        // Arc length s along a circle of radius R centred at (0, 0, R): the face bulges toward
        // -z at the centre and recedes (+z) toward its ends.
        const double a = s / o_.face_radius_m;
        x = o_.face_radius_m * std::sin(a);
        z = o_.face_radius_m * (1.0 - std::cos(a));
      }
      face_[static_cast<std::size_t>(i * kFaceSamplesY + j)] = Eigen::Vector3d(x, y, z);
    }
  }
  reset();
}

void TissueContact::reset() {
  has_prev_ = false;
  anchored_ = false;
  prev_delta_.fill(0.0);
  state_ = ContactState{};
}

double TissueContact::indentation_for_force(double x, double z, double force_N) const {
  return force_N / phantom_.contact_stiffness(x, z);
}

const ContactState& TissueContact::step(const Eigen::Isometry3d& pose, double dt) {
  ContactState& s = state_;
  const Eigen::Vector3d centre = pose.translation();
  s.stiffness_N_per_m = phantom_.contact_stiffness(centre.x(), centre.z());
  const double k_sample_scale = 1.0 / kFaceSamples;
  const double c_sample = o_.damping_N_s_per_m / kFaceSamples;

  Eigen::Vector3d force = Eigen::Vector3d::Zero(), torque = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal_sum = Eigen::Vector3d::Zero(), centroid = Eigen::Vector3d::Zero();
  int contacts = 0;
  double delta_sum = 0.0, delta_max = 0.0;
  for (int i = 0; i < kFaceSamples; ++i) {
    const Eigen::Vector3d p = pose * face_[static_cast<std::size_t>(i)];
    double delta = 0.0;
    Eigen::Vector3d n = Eigen::Vector3d::UnitY();
    const bool inside = phantom_.in_footprint(p.x(), p.z());
    if (inside) {
      n = phantom_.skin_normal(p.x(), p.z());
      delta = std::max(0.0, (phantom_.skin_height(p.x(), p.z()) - p.y()) * n.y());
    }
    // A sample that slides in over the phantom's cut edge arrives already indented: that is
    // not a compression rate, so it gets no damping force on its first step (prev = -1 marks
    // a sample outside the footprint).
    const double prev = prev_delta_[static_cast<std::size_t>(i)];
    const double rate = has_prev_ && dt > 0.0 && prev >= 0.0 ? (delta - prev) / dt : 0.0;
    prev_delta_[static_cast<std::size_t>(i)] = inside ? delta : -1.0;
    if (delta <= 0.0) continue;
    const double k = phantom_.contact_stiffness(p.x(), p.z()) * k_sample_scale;
    const double fn = std::max(0.0, k * delta + c_sample * rate);  // no adhesion
    const Eigen::Vector3d f = fn * n;
    force += f;
    torque += (p - centre).cross(f);
    normal_sum += n;
    centroid += p;
    delta_sum += delta;
    delta_max = std::max(delta_max, delta);
    ++contacts;
  }
  s.in_contact = contacts > 0;
  s.contact_fraction = static_cast<double>(contacts) / kFaceSamples;
  s.indentation_m = contacts ? delta_sum / contacts : 0.0;
  s.max_indentation_m = delta_max;
  s.normal_force_N = force.norm();

  if (!s.in_contact) {
    anchored_ = false;
    s.slipping = false;
    s.breakaway_N = 0.0;
    s.force_on_probe = force;
    s.torque_on_probe = torque;
    has_prev_ = true;
    return s;
  }
  centroid /= contacts;
  const Eigen::Vector3d n = normal_sum.normalized();
  s.contact_normal = n;
  // The bristle follows the face centre, not the centroid of the contacting samples, which
  // jumps whenever a sample enters or leaves contact.
  if (!anchored_) {
    s.anchor = centre;
    anchored_ = true;
    prev_centroid_ = centre;
  }
  // Tangential displacement from the anchor, and tangential velocity, in the skin's plane.
  const Eigen::Matrix3d tangent = Eigen::Matrix3d::Identity() - n * n.transpose();
  Eigen::Vector3d e_t = tangent * (centre - s.anchor);
  const Eigen::Vector3d v_t = has_prev_ && dt > 0.0 ? Eigen::Vector3d(tangent * (centre - prev_centroid_) / dt)
                                                     : Eigen::Vector3d::Zero();
  prev_centroid_ = centre;
  const double delta = s.indentation_m;
  const double k_t = o_.tangential_stiffness_N_per_m + o_.tangential_stiffness_growth_N_per_m2 * delta;
  s.breakaway_N = o_.gel_friction * s.normal_force_N + o_.plough_N_per_m2 * delta * delta;
  Eigen::Vector3d f_spring = -k_t * e_t;
  s.slipping = f_spring.norm() > s.breakaway_N;
  if (s.slipping) {
    // The anchor slides so that the spring sits at the breakaway force.
    const double e_allowed = s.breakaway_N / k_t;
    const Eigen::Vector3d dir = e_t.normalized();
    s.anchor = centre - dir * e_allowed;
    e_t = dir * e_allowed;
    f_spring = -k_t * e_t;
  }
  const Eigen::Vector3d f_tan = f_spring - o_.tangential_damping_N_s_per_m * v_t;
  force += f_tan;
  torque += (centroid - centre).cross(f_tan);
  s.force_on_probe = force;
  s.torque_on_probe = torque;
  has_prev_ = true;
  return s;
}

}  // namespace robus::sim
