#include "control/robot_model.h"

#include <mujoco/mujoco.h>

#include <Eigen/Eigenvalues>
#include <cctype>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <vector>

namespace robus::control {

namespace {

[[noreturn]] void refuse(const std::string& what) {
  throw std::invalid_argument("robot model: " + what);
}

}  // namespace

void RobotData::MjDataDeleter::operator()(mjData_* d) const {
  if (d) mj_deleteData(d);
}
void RobotModel::MjModelDeleter::operator()(mjModel_* m) const {
  if (m) mj_deleteModel(m);
}

RobotData::RobotData(RobotData&&) noexcept = default;
RobotData& RobotData::operator=(RobotData&&) noexcept = default;
RobotData::~RobotData() = default;
RobotModel::RobotModel(RobotModel&&) noexcept = default;
RobotModel& RobotModel::operator=(RobotModel&&) noexcept = default;
RobotModel::~RobotModel() = default;

std::string RobotModel::strip_geometry(const std::string& urdf_text) { return robot::strip_geometry(urdf_text); }

RobotModel RobotModel::from_urdf_file(const std::string& path, const Eigen::Isometry3d& tool,
                                      const RobotModelOptions& options) {
  if (path.empty()) refuse("no URDF file named");
  const robot::UrdfText urdf = robot::read_urdf(path);
  try {
    return from_urdf_string(urdf.text, tool, options);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

RobotModel RobotModel::from_urdf_string(const std::string& urdf_text, const Eigen::Isometry3d& tool,
                                      const RobotModelOptions& options) {
  if (!tool.matrix().allFinite()) refuse("non-finite tool transform");
  if (!options.gravity.allFinite()) refuse("non-finite gravity");
  if (!(options.lambda_rcond_min >= 0.0) || !(options.lambda_damping >= 0.0)) {
    refuse("lambda_rcond_min and lambda_damping must be >= 0");
  }

  // ---- Parse, validate and compile (lib/robot: the plant compiles its own copy).
  robot::SerialChainOptions chain_options;
  chain_options.tip_link = options.tip_link;
  robot::SerialChain chain = robot::load_serial_chain(urdf_text, chain_options);
  RobotModel model;
  model.robot_name_ = chain.robot_name;
  model.base_link_ = chain.base_link;
  model.tip_link_ = chain.tip_link;
  model.last_moving_link_ = chain.last_moving_link;
  model.limits_ = chain.limits;
  model.mj_joint_ = chain.mujoco_joint;
  model.mj_body_ = chain.mujoco_body;
  model.flange_offset_ = chain.flange_offset;
  model.options_ = options;
  model.tool_ = tool;
  model.body_to_task_ = model.flange_offset_ * tool;
  mjModel* m = chain.mujoco.release();
  model.mj_.reset(m);
  // Gravity is a model constant here; collisions, contacts and passive forces are not used.
  m->opt.gravity[0] = options.gravity.x();
  m->opt.gravity[1] = options.gravity.y();
  m->opt.gravity[2] = options.gravity.z();
  return model;
}

RobotData RobotModel::make_data() const {
  RobotData d;
  d.mj_.reset(mj_makeData(mj_.get()));
  if (!d.mj_) throw std::runtime_error("robot model: mj_makeData failed");
  return d;
}

void update_kinematics(const RobotModel& model, RobotData& data, const Vector7d& q) {
  const mjModel* m = model.mj_.get();
  mjData* d = data.mj_.get();
  data.q = q;
  for (int i = 0; i < kDof; ++i) d->qpos[i] = q[i];
  mj_kinematics(m, d);
  mj_comPos(m, d);  // com frames: the mass matrix and mj_jac need them

  // Task point pose.
  const int body = model.mj_body_;
  Eigen::Isometry3d body_pose = Eigen::Isometry3d::Identity();
  body_pose.linear() = Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(
      d->xmat + 9 * body);
  body_pose.translation() = Eigen::Map<const Eigen::Vector3d>(d->xpos + 3 * body);
  data.flange = body_pose * model.flange_offset_;
  const Eigen::Isometry3d task = body_pose * model.body_to_task_;
  data.position = task.translation();
  data.rotation = task.linear();

  // Jacobian at the task point.
  Eigen::Matrix<double, 3, kDof, Eigen::RowMajor> jp, jr;
  mj_jac(m, d, jp.data(), jr.data(), data.position.data(), body);
  data.J.topRows<3>() = jp;
  data.J.bottomRows<3>() = jr;
}

void update(const RobotModel& model, RobotData& data, const Vector7d& q, const Vector7d& dq) {
  const mjModel* m = model.mj_.get();
  mjData* d = data.mj_.get();
  data.dq = dq;
  for (int i = 0; i < kDof; ++i) d->qvel[i] = 0.0;
  // Positions, com frames, task point and Jacobian; then the mass matrix.
  update_kinematics(model, data, q);
  mj_crb(m, d);
  mj_fullM(m, data.A.data(), d->qM);  // symmetric: row/column major does not matter
  // Gravity: RNE with dq = 0; then b + g with dq.
  mj_comVel(m, d);
  mj_rne(m, d, 0, data.g.data());
  for (int i = 0; i < kDof; ++i) d->qvel[i] = dq[i];
  mj_comVel(m, d);
  Vector7d c;
  mj_rne(m, d, 0, c.data());
  data.b = c - data.g;

  // Jdot dq, analytic for a serial chain of hinges: column i is [z_i x (p - a_i); z_i] with
  // z_i, a_i the joint axis and anchor in world; dz_i/dt = w_{i-1} x z_i, where w_{i-1} is the
  // angular velocity of the parent link, and da_i/dt = velocity of a_i on the parent link.
  const Eigen::Vector3d vp = data.J.topRows<3>() * dq;
  Eigen::Vector3d w = Eigen::Vector3d::Zero();  // angular velocity of the parent link
  Eigen::Vector3d lin = Eigen::Vector3d::Zero(), ang = Eigen::Vector3d::Zero();
  Eigen::Matrix<double, 3, kDof> z, a;
  for (int i = 0; i < kDof; ++i) {
    const int jid = model.mj_joint_[i];
    z.col(i) = Eigen::Map<const Eigen::Vector3d>(d->xaxis + 3 * jid);
    a.col(i) = Eigen::Map<const Eigen::Vector3d>(d->xanchor + 3 * jid);
  }
  for (int i = 0; i < kDof; ++i) {
    Eigen::Vector3d va = Eigen::Vector3d::Zero();  // velocity of anchor i
    for (int j = 0; j < i; ++j) va += dq[j] * z.col(j).cross(a.col(i) - a.col(j));
    const Eigen::Vector3d zdot = w.cross(z.col(i));
    ang += dq[i] * zdot;
    lin += dq[i] * (zdot.cross(data.position - a.col(i)) + z.col(i).cross(vp - va));
    w += dq[i] * z.col(i);
  }
  data.Jdot_dq.head<3>() = lin;
  data.Jdot_dq.tail<3>() = ang;

  update_operational_space(model, data);
}

void update_operational_space(const RobotModel& model, RobotData& data) {
  data.A_llt.compute(data.A);
  data.Ainv_JT = data.A_llt.solve(data.J.transpose());
  data.Lambda_inv.noalias() = data.J * data.Ainv_JT;
  data.Lambda_inv = 0.5 * (data.Lambda_inv + data.Lambda_inv.transpose()).eval();
  data.lambda_llt_.compute(data.Lambda_inv);
  const bool ok = data.lambda_llt_.info() == Eigen::Success;
  data.lambda_rcond = ok ? data.lambda_llt_.rcond() : 0.0;
  if (ok && data.lambda_rcond >= model.options_.lambda_rcond_min) {
    data.lambda_damped = false;
    data.Lambda.setIdentity();
    data.lambda_llt_.solveInPlace(data.Lambda);
  } else {
    // Damped inverse on the eigenvalues s_i of Lambda_inv: s / (s^2 + (damping * s_max)^2);
    // eigenvalues <= 0 (numerical) contribute nothing. Only near singularities.
    data.lambda_damped = true;
    Eigen::SelfAdjointEigenSolver<Matrix6d> es(data.Lambda_inv);
    const Vector6d s = es.eigenvalues();
    const double smax = std::max(s.maxCoeff(), 0.0);
    const double l2 = std::pow(model.options_.lambda_damping * smax, 2);
    Vector6d inv;
    for (int i = 0; i < 6; ++i) {
      const double den = s[i] * s[i] + l2;
      inv[i] = (s[i] > 0.0 && den > 0.0) ? s[i] / den : 0.0;
    }
    data.Lambda.noalias() = es.eigenvectors() * inv.asDiagonal() * es.eigenvectors().transpose();
  }
  data.Jbar.noalias() = data.Ainv_JT * data.Lambda;
  data.mu.noalias() = data.Jbar.transpose() * data.b;
  data.mu.noalias() -= data.Lambda * data.Jdot_dq;
  data.p.noalias() = data.Jbar.transpose() * data.g;
  data.N.setIdentity();
  data.N.noalias() -= data.Jbar * data.J;
}

}  // namespace robus::control
