#include "sim/simulated_arm.h"

#include <cmath>
#include <algorithm>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <mujoco/mujoco.h>

#include "core/errors.h"

namespace robus::sim {

Eigen::Isometry3d SimulatedArmOptions::default_phantom_placement() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  // Columns: where the phantom's x, y, z axes point in the base frame.
  T.linear().col(0) = Eigen::Vector3d(0, 1, 0);   // phantom right  -> base +y
  T.linear().col(1) = Eigen::Vector3d(0, 0, 1);   // phantom up     -> base +z
  T.linear().col(2) = Eigen::Vector3d(1, 0, 0);   // phantom head   -> base +x
  T.translation() = Eigen::Vector3d(0.50, 0.0, -0.20);
  return T;
}

namespace {

robot::SerialChain plant_chain(const std::string& urdf_text, const SimulatedArmOptions& o) {
  robot::SerialChainOptions co;
  co.tip_link = o.tip_link;
  return robot::load_serial_chain(urdf_text, co);
}

// The start posture must be one the safety layer accepts: a posture outside this arm's limits
// (e.g. the Panda's default on an arm with a shorter elbow range) would otherwise be a safety
// stop at the first cycle instead of a configuration error before the arm moves.
void check_initial_posture(const robot::SerialChain& chain, const SimulatedArmOptions& o) {
  if (!o.initial_q.allFinite()) throw std::invalid_argument("sim.initial_q_rad is not finite");
  for (int i = 0; i < robot::kDof; ++i) {
    const robot::JointLimits& l = chain.limits[i];
    if (l.continuous) continue;
    const double q = o.initial_q[i];
    if (q >= l.lower + o.initial_q_margin_rad && q <= l.upper - o.initial_q_margin_rad) continue;
    char buf[320];
    std::snprintf(buf, sizeof buf,
                  "sim.initial_q_rad: joint %d ('%s') starts at %.3f rad, outside its limits [%.3f, %.3f] less the "
                  "%.3f rad safety margin; give the simulated arm a start posture for this robot (the default "
                  "is the built-in Panda's)",
                  i + 1, l.name.c_str(), q, l.lower, l.upper, o.initial_q_margin_rad);
    throw std::invalid_argument(buf);
  }
}

}  // namespace

SimulatedArm::SimulatedArm(const std::string& urdf_text, const Phantom& phantom, const SimulatedArmOptions& o)
    : chain_(plant_chain(urdf_text, o)), phantom_(phantom), o_(o), contact_(phantom, o.contact), ft_(o.ft),
      rng_(o.seed) {
  if (!o_.tool.matrix().allFinite()) throw std::invalid_argument("simulated arm: non-finite tool transform");
  check_initial_posture(chain_, o_);
  m_ = mj_copyModel(nullptr, chain_.mujoco.get());
  nominal_ = mj_copyModel(nullptr, chain_.mujoco.get());
  if (!m_ || !nominal_) throw RuntimeFailure("cannot copy the MuJoCo model of the arm");
  if (m_->nv != 7 || m_->nq != 7) throw RuntimeFailure("the simulated arm needs a 7-DOF MuJoCo model");
  m_->opt.timestep = o_.timestep_s;
  m_->opt.disableflags |= mjDSBL_CONTACT;  // the tissue contact is applied as an external wrench
  const robot::JointFrictionParameters& fr = o_.friction;
  const bool stribeck = fr.model == robot::JointFrictionModel::kStribeck;
  for (int i = 0; i < m_->nv; ++i) {
    m_->dof_damping[i] = o_.joint_damping + (stribeck ? fr.viscous_Nms[i] : 0.0);
    m_->dof_frictionloss[i] = o_.joint_friction[i] + (stribeck ? fr.coulomb_Nm[i] : 0.0);
  }
  body_ = mj_name2id(m_, mjOBJ_BODY, chain_.last_moving_link.c_str());
  if (body_ < 0) throw RuntimeFailure("MuJoCo model has no body " + chain_.last_moving_link);
  if (o_.payload_error_kg > 0.0) add_payload(m_, o_.payload_error_kg);
  if (o_.payload_error_kg < 0.0) add_payload(nominal_, -o_.payload_error_kg);
  if (o_.command_latency_cycles < 0) throw std::invalid_argument("simulated arm: negative command latency");
  in_flight_.assign(static_cast<std::size_t>(o_.command_latency_cycles) + 1, arm::Vector7d::Zero());
  {
    std::mt19937_64 direction_rng(o_.seed + 101);
    std::normal_distribution<double> g(0.0, 1.0);
    Eigen::Vector3d d(g(direction_rng), g(direction_rng), g(direction_rng));
    if (d.norm() > 1e-9) ft_drift_direction_ = d.normalized();
  }
  d_ = mj_makeData(m_);
  nominal_d_ = mj_makeData(nominal_);
  mj_setConst(m_, d_);
  for (int i = 0; i < 7; ++i) d_->qpos[i] = o_.initial_q[i];
  mj_forward(m_, d_);
  phantom_from_base_ = o_.base_from_phantom.inverse();
  if (o_.images) bmode_ = std::make_unique<BModeSimulator>(phantom_, o_.probe, o_.seed);
  sense();
}

// The payload as a solid cylinder (its axis along the body's z) folded into the body: the mass,
// the centre of mass and the inertia about the new centre (parallel axes), re-diagonalised.
void SimulatedArm::add_payload(mjModel_* model, double mass_kg) const {
  const double m0 = model->body_mass[body_];
  Eigen::Map<Eigen::Vector3d> ipos(model->body_ipos + 3 * body_);
  const Eigen::Vector3d c0 = ipos, c1 = o_.payload_offset_m;
  const Eigen::Vector3d com = (m0 * c0 + mass_kg * c1) / (m0 + mass_kg);
  const Eigen::Quaterniond q0(model->body_iquat[4 * body_], model->body_iquat[4 * body_ + 1],
                              model->body_iquat[4 * body_ + 2], model->body_iquat[4 * body_ + 3]);
  const Eigen::Matrix3d R0 = q0.normalized().toRotationMatrix();
  const Eigen::Vector3d d0(model->body_inertia[3 * body_], model->body_inertia[3 * body_ + 1],
                           model->body_inertia[3 * body_ + 2]);
  const double r = o_.payload_radius_m, l = o_.payload_length_m;
  const double i_radial = mass_kg * (3.0 * r * r + l * l) / 12.0, i_axial = mass_kg * r * r / 2.0;
  const auto shifted = [](double m, const Eigen::Vector3d& d) {  // parallel-axis term
    return m * (d.squaredNorm() * Eigen::Matrix3d::Identity() - d * d.transpose());
  };
  const Eigen::Matrix3d inertia = R0 * d0.asDiagonal() * R0.transpose() + shifted(m0, c0 - com) +
                                  Eigen::Vector3d(i_radial, i_radial, i_axial).asDiagonal().toDenseMatrix() +
                                  shifted(mass_kg, c1 - com);
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(inertia);
  Eigen::Matrix3d axes = eig.eigenvectors();
  if (axes.determinant() < 0.0) axes.col(2) = -axes.col(2);
  const Eigen::Quaterniond q1(axes);
  model->body_mass[body_] = m0 + mass_kg;
  ipos = com;
  for (int k = 0; k < 3; ++k) model->body_inertia[3 * body_ + k] = eig.eigenvalues()[k];
  model->body_iquat[4 * body_] = q1.w();
  model->body_iquat[4 * body_ + 1] = q1.x();
  model->body_iquat[4 * body_ + 2] = q1.y();
  model->body_iquat[4 * body_ + 3] = q1.z();
}

arm::Vector7d SimulatedArm::velocity_friction() const {
  arm::Vector7d dq;
  for (int i = 0; i < 7; ++i) dq[i] = d_->qvel[i];
  robot::JointFrictionParameters fr = o_.friction;
  if (fr.model == robot::JointFrictionModel::kStribeck) {
    // The Coulomb level and the viscous part are the MuJoCo model's; the Stribeck excess here.
    fr.coulomb_Nm.setZero();
    fr.viscous_Nms.setZero();
    fr.sign_smoothing_rad_per_s = 0.0;
  }
  const arm::Vector7d tau_f = robot::joint_friction_torque(fr, dq);
  arm::Vector7d resisting;
  for (int i = 0; i < 7; ++i) {
    const double stop_in_one_step = d_->qM[m_->dof_Madr[i]] * std::abs(dq[i]) / o_.timestep_s;
    resisting[i] = -std::clamp(tau_f[i], -stop_in_one_step, stop_in_one_step);
  }
  return resisting;
}

SimulatedArm::~SimulatedArm() {
  if (d_) mj_deleteData(d_);
  if (nominal_d_) mj_deleteData(nominal_d_);
  if (m_) mj_deleteModel(m_);
  if (nominal_) mj_deleteModel(nominal_);
}

Eigen::Isometry3d SimulatedArm::probe_in_base() const {
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.translation() = Eigen::Map<const Eigen::Vector3d>(d_->xpos + 3 * body_);
  body.linear() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d_->xmat + 9 * body_);
  return body * chain_.flange_offset * o_.tool;
}

Eigen::Isometry3d SimulatedArm::probe_in_phantom() const { return phantom_from_base_ * probe_in_base(); }

void SimulatedArm::command(const arm::Vector7d& tau) {
  if (!tau.allFinite()) {
    command_.setZero();
    throw SafetyStop("non-finite torque command refused by the simulated arm");
  }
  command_ = tau;
}

void SimulatedArm::sense() {
  state_.t = d_->time;
  for (int i = 0; i < 7; ++i) {
    state_.q[i] = d_->qpos[i];
    state_.dq[i] = d_->qvel[i];
  }
  // The wrist F/T sees the contact wrench: what the probe applies on the tissue, about the
  // flange, in the flange frame.
  Eigen::Isometry3d body = Eigen::Isometry3d::Identity();
  body.translation() = Eigen::Map<const Eigen::Vector3d>(d_->xpos + 3 * body_);
  body.linear() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(d_->xmat + 9 * body_);
  const Eigen::Isometry3d flange = body * chain_.flange_offset;
  const Eigen::Isometry3d probe = flange * o_.tool;
  const ContactState& c = contact_.state();
  const Eigen::Matrix3d R_bp = o_.base_from_phantom.linear();
  const Eigen::Vector3d f_env = -(R_bp * c.force_on_probe);
  const Eigen::Vector3d t_env_face = -(R_bp * c.torque_on_probe);
  const Eigen::Vector3d t_env_flange = t_env_face + (probe.translation() - flange.translation()).cross(f_env);
  Wrench w{flange.linear().transpose() * f_env, flange.linear().transpose() * t_env_flange};
  Wrench m = ft_.measure(w);
  m.force += o_.ft_bias_drift_N_per_s * d_->time * ft_drift_direction_;
  if (o_.fault_ft_freeze_at_s >= 0.0 && d_->time >= o_.fault_ft_freeze_at_s) return;  // stale from now on
  wrench_.t = d_->time;
  wrench_.force = m.force;
  wrench_.torque = m.torque;
  wrench_.valid = true;
  if (o_.fault_ft_nonfinite_at_s >= 0.0 && d_->time >= o_.fault_ft_nonfinite_at_s)
    wrench_.force.x() = std::numeric_limits<double>::quiet_NaN();
}

bool SimulatedArm::latest(arm::UltrasoundFrame& f) const {
  if (!image_ || !bmode_) return false;
  f.t = image_->t;
  f.index = image_->index;
  f.width = image_->pixels.cols;
  f.height = image_->pixels.rows;
  f.pixels = image_->pixels.ptr<std::uint8_t>(0);
  f.spacing_x_m = bmode_->spacing_x_m();
  f.spacing_y_m = bmode_->spacing_y_m();
  f.image_to_probe = bmode_->image_to_probe();
  return true;
}

void SimulatedArm::wait_cycle() {
  const double dt = o_.timestep_s;
  // Contact wrench from the probe pose, applied at the last body's centre of mass.
  const Eigen::Isometry3d probe_b = probe_in_base();
  const ContactState& c = contact_.step(phantom_from_base_ * probe_b, dt);
  const Eigen::Matrix3d R_bp = o_.base_from_phantom.linear();
  const Eigen::Vector3d F = R_bp * c.force_on_probe;
  const Eigen::Vector3d tau_face = R_bp * c.torque_on_probe;
  const Eigen::Vector3d com = Eigen::Map<const Eigen::Vector3d>(d_->xipos + 3 * body_);
  const Eigen::Vector3d tau_com = tau_face + (probe_b.translation() - com).cross(F);
  for (int k = 0; k < 6 * m_->nbody; ++k) d_->xfrc_applied[k] = 0.0;
  for (int k = 0; k < 3; ++k) {
    d_->xfrc_applied[6 * body_ + k] = F[k];
    d_->xfrc_applied[6 * body_ + 3 + k] = tau_com[k];
  }
  // The arm's own gravity compensation with its nominal model (no payload error).
  for (int i = 0; i < nominal_->nq; ++i) nominal_d_->qpos[i] = d_->qpos[i];
  for (int i = 0; i < nominal_->nv; ++i) nominal_d_->qvel[i] = 0.0;
  mj_kinematics(nominal_, nominal_d_);
  mj_comPos(nominal_, nominal_d_);
  mj_rne(nominal_, nominal_d_, 0, gravity_);  // qvel = 0, no acceleration: gravity alone
  // The command sent now is applied command_latency_cycles cycles later.
  in_flight_[in_flight_next_] = command_;
  in_flight_next_ = (in_flight_next_ + 1) % in_flight_.size();
  const arm::Vector7d& motor = in_flight_[in_flight_next_];
  const arm::Vector7d friction = velocity_friction();
  for (int i = 0; i < 7; ++i) {
    const double applied = motor[i] + (o_.compensate_gravity ? gravity_[i] : 0.0) + o_.torque_noise_Nm * gauss_(rng_);
    d_->qfrc_applied[i] = applied + friction[i];
    state_.tau[i] = applied;
  }
  mj_step(m_, d_);
  sense();
  if (bmode_ && d_->time + 1e-12 >= next_image_t_) {
    if (!image_) image_.emplace();
    image_->probe_in_phantom = probe_in_phantom();
    image_->index = frames_++;
    bmode_->render(image_->probe_in_phantom, image_->index, image_->pixels);
    image_->t = d_->time;
    next_image_t_ += 1.0 / o_.image_rate_hz;
  }
}

}  // namespace robus::sim
