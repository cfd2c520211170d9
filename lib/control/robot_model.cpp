#include "control/robot_model.h"

#include <mujoco/mujoco.h>
#include <urdf_model/model.h>
#include <urdf_parser/urdf_parser.h>

#include <Eigen/Eigenvalues>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <vector>

namespace robus::control {

namespace {

[[noreturn]] void refuse(const std::string& what) {
  throw std::invalid_argument("robot model: " + what);
}

bool finite3(double x, double y, double z) {
  return std::isfinite(x) && std::isfinite(y) && std::isfinite(z);
}

void checkPose(const urdf::Pose& pose, const std::string& where) {
  const auto& p = pose.position;
  const auto& r = pose.rotation;
  if (!finite3(p.x, p.y, p.z) || !finite3(r.x, r.y, r.z) || !std::isfinite(r.w)) {
    refuse("non-finite <origin> in " + where);
  }
}

Eigen::Isometry3d toIsometry(const urdf::Pose& pose) {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  Eigen::Quaterniond qr(pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z);
  t.linear() = qr.normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(pose.position.x, pose.position.y, pose.position.z);
  return t;
}

bool isMoving(const urdf::Joint& j) {
  return j.type != urdf::Joint::FIXED && j.type != urdf::Joint::UNKNOWN;
}

// Remove every <tag ...>...</tag> and <tag .../> element. URDF never nests visual/collision.
void stripElement(std::string& s, const std::string& tag) {
  const std::string open = "<" + tag;
  const std::string close = "</" + tag;
  size_t pos = 0;
  while ((pos = s.find(open, pos)) != std::string::npos) {
    const size_t after = pos + open.size();
    if (after >= s.size()) break;
    const char c = s[after];
    if (!(c == '>' || c == '/' || std::isspace(static_cast<unsigned char>(c)))) {
      pos = after;  // e.g. <visualization>: not ours
      continue;
    }
    const size_t gt = s.find('>', after);
    if (gt == std::string::npos) break;  // malformed: leave it to the parser
    size_t end;
    if (s[gt - 1] == '/') {
      end = gt + 1;
    } else {
      const size_t c2 = s.find(close, gt);
      if (c2 == std::string::npos) break;
      const size_t gt2 = s.find('>', c2);
      if (gt2 == std::string::npos) break;
      end = gt2 + 1;
    }
    s.erase(pos, end - pos);
  }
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

std::string RobotModel::stripGeometry(const std::string& urdf_text) {
  std::string s = urdf_text;
  // Comments first: they may contain element-like text.
  size_t pos = 0;
  while ((pos = s.find("<!--", pos)) != std::string::npos) {
    const size_t end = s.find("-->", pos + 4);
    if (end == std::string::npos) break;
    s.erase(pos, end + 3 - pos);
  }
  stripElement(s, "visual");
  stripElement(s, "collision");
  return s;
}

RobotModel RobotModel::fromUrdfFile(const std::string& path, const Eigen::Isometry3d& tool,
                                    const RobotModelOptions& options) {
  std::ifstream in(path, std::ios::binary);
  if (!in) refuse(path + ": cannot open URDF file");
  std::ostringstream ss;
  ss << in.rdbuf();
  try {
    return fromUrdfString(ss.str(), tool, options);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(path + ": " + e.what());
  }
}

RobotModel RobotModel::fromUrdfString(const std::string& urdf_text, const Eigen::Isometry3d& tool,
                                      const RobotModelOptions& options) {
  if (!tool.matrix().allFinite()) refuse("non-finite tool transform");
  if (!options.gravity.allFinite()) refuse("non-finite gravity");
  if (!(options.lambda_rcond_min >= 0.0) || !(options.lambda_damping >= 0.0)) {
    refuse("lambda_rcond_min and lambda_damping must be >= 0");
  }

  // ---- Parse and validate with urdfdom.
  const std::string stripped = stripGeometry(urdf_text);
  urdf::ModelInterfaceSharedPtr urdf;
  try {
    urdf = urdf::parseURDF(stripped);
  } catch (const std::exception& e) {
    refuse(std::string("malformed URDF: ") + e.what());
  }
  if (!urdf) refuse("malformed URDF (urdfdom could not parse it)");
  urdf::LinkConstSharedPtr root = urdf->getRoot();
  if (!root) refuse("URDF has no root link");

  RobotModel model;
  model.robot_name_ = urdf->getName();
  model.base_link_ = root->name;
  model.options_ = options;
  model.tool_ = tool;

  // Tip link.
  urdf::LinkConstSharedPtr tip;
  if (!options.tip_link.empty()) {
    tip = urdf->getLink(options.tip_link);
    if (!tip) refuse("tip link '" + options.tip_link + "' is not in the URDF");
  } else {
    std::vector<urdf::LinkSharedPtr> links;
    urdf->getLinks(links);
    for (const auto& l : links) {
      if (l->child_links.empty()) {
        if (tip) {
          refuse("the URDF tree has several leaf links ('" + tip->name + "', '" + l->name +
                 "'): name the flange link (tip_link)");
        }
        tip = l;
      }
    }
    if (!tip) refuse("URDF has no leaf link");
  }
  model.tip_link_ = tip->name;

  // Chain root -> tip (walking up from the tip).
  std::vector<urdf::JointConstSharedPtr> chain;
  for (urdf::LinkConstSharedPtr l = tip; l && l != root; l = l->getParent()) {
    if (!l->parent_joint) refuse("link '" + l->name + "' has no parent joint");
    chain.insert(chain.begin(), l->parent_joint);
  }
  int moving = 0;
  for (const auto& j : chain) {
    checkPose(j->parent_to_joint_origin_transform, "joint '" + j->name + "'");
    if (j->type == urdf::Joint::REVOLUTE || j->type == urdf::Joint::CONTINUOUS) {
      ++moving;
    } else if (j->type != urdf::Joint::FIXED) {
      refuse("joint '" + j->name + "' is neither revolute, continuous nor fixed");
    }
  }
  if (moving != kDof) {
    refuse("the chain " + root->name + " -> " + tip->name + " has " + std::to_string(moving) +
           " revolute/continuous joints, expected exactly 7");
  }
  {  // No other movable joint anywhere (MuJoCo would add degrees of freedom).
    int total = 0;
    for (const auto& [name, j] : urdf->joints_) {
      if (j && isMoving(*j)) ++total;
    }
    if (total != kDof) {
      refuse("the URDF has " + std::to_string(total) +
             " movable joints; only a bare serial 7-DOF arm is supported");
    }
  }

  // Limits, inertials, finiteness; flange offset = fixed joints after the 7th joint.
  int k = 0;
  urdf::LinkConstSharedPtr last_moving;
  for (const auto& j : chain) {
    if (!isMoving(*j)) {
      if (last_moving) model.flange_offset_ = model.flange_offset_ *
                                              toIsometry(j->parent_to_joint_origin_transform);
      continue;
    }
    model.flange_offset_.setIdentity();
    const auto& ax = j->axis;
    if (!finite3(ax.x, ax.y, ax.z) || ax.x * ax.x + ax.y * ax.y + ax.z * ax.z < 1e-12) {
      refuse("joint '" + j->name + "' has a non-finite or zero axis");
    }
    JointLimits& lim = model.limits_[k];
    lim.name = j->name;
    lim.continuous = j->type == urdf::Joint::CONTINUOUS;
    if (j->limits) {
      if (!lim.continuous) {
        lim.lower = j->limits->lower;
        lim.upper = j->limits->upper;
        if (!std::isfinite(lim.lower) || !std::isfinite(lim.upper)) {
          refuse("joint '" + j->name + "' has non-finite position limits");
        }
        if (lim.lower > lim.upper) refuse("joint '" + j->name + "' has lower > upper");
      }
      lim.velocity = j->limits->velocity;
      lim.effort = j->limits->effort;
      if (!std::isfinite(lim.velocity) || !std::isfinite(lim.effort) || lim.velocity < 0 ||
          lim.effort < 0) {
        refuse("joint '" + j->name + "' has non-finite or negative velocity/effort limits");
      }
    } else if (!lim.continuous) {
      refuse("revolute joint '" + j->name + "' has no <limit>");
    }
    urdf::LinkConstSharedPtr child = urdf->getLink(j->child_link_name);
    if (!child) refuse("joint '" + j->name + "' has no child link");
    const auto& in = child->inertial;
    if (!in) refuse("link '" + child->name + "' (moved by '" + j->name + "') has no <inertial>");
    checkPose(in->origin, "the inertial of link '" + child->name + "'");
    if (!std::isfinite(in->mass) || !finite3(in->ixx, in->iyy, in->izz) ||
        !finite3(in->ixy, in->ixz, in->iyz)) {
      refuse("link '" + child->name + "' has a non-finite mass or inertia");
    }
    if (!(in->mass > 0.0)) refuse("link '" + child->name + "' has a non-positive mass");
    last_moving = child;
    ++k;
  }
  model.last_moving_link_ = last_moving->name;
  // Inertials of fixed links (e.g. a flange or root) must still be finite.
  {
    std::vector<urdf::LinkSharedPtr> links;
    urdf->getLinks(links);
    for (const auto& l : links) {
      if (!l->inertial) continue;
      const auto& in = l->inertial;
      checkPose(in->origin, "the inertial of link '" + l->name + "'");
      if (!std::isfinite(in->mass) || !finite3(in->ixx, in->iyy, in->izz) ||
          !finite3(in->ixy, in->ixz, in->iyz)) {
        refuse("link '" + l->name + "' has a non-finite mass or inertia");
      }
    }
  }
  model.body_to_task_ = model.flange_offset_ * tool;

  // ---- MuJoCo from the stripped text through a virtual file system.
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* vname = "robus_robot_model.urdf";
  if (mj_makeEmptyFileVFS(vfs.get(), vname, static_cast<int>(stripped.size())) != 0) {
    refuse("cannot create MuJoCo virtual file");
  }
  const int fi = mj_findFileVFS(vfs.get(), vname);
  std::memcpy(vfs->filedata[fi], stripped.data(), stripped.size());
  char err[1000] = {0};
  mjModel* m = mj_loadXML(vname, vfs.get(), err, sizeof(err));
  mj_deleteVFS(vfs.get());
  if (!m) refuse(std::string("MuJoCo could not load the URDF: ") + err);
  model.mj_.reset(m);
  if (m->nv != kDof || m->nq != kDof) {
    refuse("MuJoCo model has " + std::to_string(m->nv) + " degrees of freedom, expected 7");
  }
  k = 0;
  for (const auto& j : chain) {
    if (!isMoving(*j)) continue;
    const int id = mj_name2id(m, mjOBJ_JOINT, j->name.c_str());
    if (id < 0) refuse("MuJoCo model lost joint '" + j->name + "'");
    if (m->jnt_type[id] != mjJNT_HINGE || m->jnt_dofadr[id] != k || m->jnt_qposadr[id] != k) {
      refuse("MuJoCo joint '" + j->name + "' is not hinge number " + std::to_string(k));
    }
    model.mj_joint_[k] = id;
    ++k;
  }
  model.mj_body_ = m->jnt_bodyid[model.mj_joint_[kDof - 1]];
  // Gravity is a model constant here; collisions, contacts and passive forces are not used.
  m->opt.gravity[0] = options.gravity.x();
  m->opt.gravity[1] = options.gravity.y();
  m->opt.gravity[2] = options.gravity.z();
  return model;
}

RobotData RobotModel::makeData() const {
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

  updateOperationalSpace(model, data);
}

void updateOperationalSpace(const RobotModel& model, RobotData& data) {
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
