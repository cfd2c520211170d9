#pragma once
// Robot model of the operational-space controller (Khatib's formulation as used by Piedra,
// Jeffrey & Khatib): joint-space dynamics of a serial 7-DOF arm loaded from URDF and the
// task-space quantities at the task point, the probe face centre (J = J_c in the paper).
//
// Pinocchio style: RobotModel is immutable after construction; RobotData is the preallocated
// scratch/output struct; update(model, data, q, dq) fills every quantity and allocates nothing.
// MuJoCo 2.2 (the SerialChain of lib/robot: mj_loadXML on a geometry-stripped copy of the URDF)
// does the rigid-body work.
// Conventions (frames, row order, how each term is computed): docs/robot-model.md.
//
// Frames: "base" = the URDF root link frame (MuJoCo's world). Every vector and matrix below is
// expressed in the base frame. Twists/Jacobian rows: linear (3) first, then angular (3).
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <limits>
#include <memory>
#include <string>

#include "robot/serial_chain.h"

struct mjModel_;
struct mjData_;

namespace robus::control {

inline constexpr int kDof = robot::kDof;

using Vector6d = Eigen::Matrix<double, 6, 1>;
using Vector7d = Eigen::Matrix<double, kDof, 1>;
using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Matrix7d = Eigen::Matrix<double, kDof, kDof>;
using Matrix6x7d = Eigen::Matrix<double, 6, kDof>;
using Matrix7x6d = Eigen::Matrix<double, kDof, 6>;

// Limits of one actuated joint as written in the URDF (lib/robot/serial_chain.h).
using JointLimits = robot::JointLimits;

struct RobotModelOptions {
  // Link whose frame is the flange. Empty: the single leaf link of the URDF tree (an error if
  // the tree has several leaves).
  std::string tip_link;
  // Lambda^-1 = J A^-1 J^T is inverted by Cholesky while its reciprocal condition number
  // estimate (Eigen's LLT::rcond, 1-norm) is at least this; below it (or if Cholesky fails)
  // a damped eigen-inverse is used: Lambda = V diag(s / (s^2 + (damping * s_max)^2)) V^T.
  double lambda_rcond_min = 1e-7;
  double lambda_damping = 1e-8;
  // Gravity in the base frame (m/s^2).
  Eigen::Vector3d gravity{0.0, 0.0, -9.81};
};

class RobotModel;

// Scratch and outputs of update(). Make it with RobotModel::make_data(); one per thread.
struct RobotData {
  RobotData() = default;
  RobotData(RobotData&&) noexcept;
  RobotData& operator=(RobotData&&) noexcept;
  RobotData(const RobotData&) = delete;
  RobotData& operator=(const RobotData&) = delete;
  ~RobotData();

  // Inputs of the last update (rad, rad/s), chain order.
  Vector7d q = Vector7d::Zero();
  Vector7d dq = Vector7d::Zero();

  // Joint space: tau = A ddq + b + g.
  Matrix7d A = Matrix7d::Zero();  // mass matrix A(q)
  Vector7d b = Vector7d::Zero();  // Coriolis/centrifugal b(q, dq)
  Vector7d g = Vector7d::Zero();  // gravity g(q)

  // Task point (probe face centre = flange * tool).
  Eigen::Vector3d position = Eigen::Vector3d::Zero();     // in the base frame (m)
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();  // task frame axes in the base frame
  Eigen::Isometry3d flange = Eigen::Isometry3d::Identity();  // base -> flange
  Matrix6x7d J = Matrix6x7d::Zero();   // [v; w] = J dq, v = velocity of the task point
  Vector6d Jdot_dq = Vector6d::Zero();  // dJ/dt dq (analytic, see docs)

  // Operational space (Khatib).
  Matrix6d Lambda_inv = Matrix6d::Zero();  // J A^-1 J^T
  Matrix6d Lambda = Matrix6d::Zero();      // (J A^-1 J^T)^-1, damped near singularities
  Matrix7x6d Jbar = Matrix7x6d::Zero();    // A^-1 J^T Lambda
  Vector6d mu = Vector6d::Zero();          // Jbar^T b - Lambda Jdot dq
  Vector6d p = Vector6d::Zero();           // Jbar^T g
  Matrix7d N = Matrix7d::Identity();       // I - Jbar J; tau_null = N^T tau_0
  bool lambda_damped = false;              // true if the damped inverse was used
  double lambda_rcond = 0.0;               // rcond estimate of Lambda_inv (0 if LLT failed)

  // Intermediate results kept for callers (and to avoid allocation).
  Eigen::LLT<Matrix7d> A_llt;  // Cholesky of A
  Matrix7x6d Ainv_JT = Matrix7x6d::Zero();

 private:
  friend class RobotModel;
  friend void update(const RobotModel&, RobotData&, const Vector7d&, const Vector7d&);
  friend void update_operational_space(const RobotModel&, RobotData&);
  friend void update_kinematics(const RobotModel&, RobotData&, const Vector7d&);
  struct MjDataDeleter {
    void operator()(mjData_* d) const;
  };
  std::unique_ptr<mjData_, MjDataDeleter> mj_;
  Eigen::LLT<Matrix6d> lambda_llt_;
};

class RobotModel {
 public:
  // Load a serial arm with exactly 7 revolute/continuous joints between the root link and the
  // tip link. tool = flange -> probe face centre. Throws std::invalid_argument on an unreadable
  // file, a malformed URDF, a chain without exactly 7 revolute/continuous joints (or with other
  // movable joints), a moving link without an <inertial>, or non-finite values.
  static RobotModel from_urdf_file(const std::string& path,
                                 const Eigen::Isometry3d& tool = Eigen::Isometry3d::Identity(),
                                 const RobotModelOptions& options = {});
  static RobotModel from_urdf_string(const std::string& urdf_text,
                                   const Eigen::Isometry3d& tool = Eigen::Isometry3d::Identity(),
                                   const RobotModelOptions& options = {});

  RobotModel(RobotModel&&) noexcept;
  RobotModel& operator=(RobotModel&&) noexcept;
  RobotModel(const RobotModel&) = delete;
  RobotModel& operator=(const RobotModel&) = delete;
  ~RobotModel();

  RobotData make_data() const;

  const std::string& robot_name() const { return robot_name_; }
  const std::string& base_link() const { return base_link_; }
  const std::string& tip_link() const { return tip_link_; }
  // Child link of the 7th joint (the MuJoCo body the flange is fused into).
  const std::string& last_moving_link() const { return last_moving_link_; }
  const std::array<JointLimits, kDof>& joint_limits() const { return limits_; }
  // Last moving link -> flange (the fixed joints MuJoCo fuses away).
  const Eigen::Isometry3d& flange_offset() const { return flange_offset_; }
  // Flange -> task point (the probe tool transform given by the caller).
  const Eigen::Isometry3d& tool_transform() const { return tool_; }
  const RobotModelOptions& options() const { return options_; }
  // Underlying MuJoCo model (read-only).
  const mjModel_* mujoco() const { return mj_.get(); }

  // The URDF text with <visual> and <collision> elements (and comments) removed: what is given
  // to mj_loadXML through a virtual file system. Exposed for tests and diagnostics.
  static std::string strip_geometry(const std::string& urdf_text);

 private:
  RobotModel() = default;
  friend void update(const RobotModel&, RobotData&, const Vector7d&, const Vector7d&);
  friend void update_operational_space(const RobotModel&, RobotData&);
  friend void update_kinematics(const RobotModel&, RobotData&, const Vector7d&);
  struct MjModelDeleter {
    void operator()(mjModel_* m) const;
  };
  std::unique_ptr<mjModel_, MjModelDeleter> mj_;
  std::string robot_name_, base_link_, tip_link_, last_moving_link_;
  std::array<JointLimits, kDof> limits_;
  std::array<int, kDof> mj_joint_{};  // MuJoCo joint id per chain joint
  int mj_body_ = -1;                  // MuJoCo body of last_moving_link()
  Eigen::Isometry3d flange_offset_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d tool_ = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d body_to_task_ = Eigen::Isometry3d::Identity();
  RobotModelOptions options_;
};

// Fill every quantity of data for the joint state (q, dq). No heap allocation. Inputs must be
// finite (not checked here: the caller validates sensor data).
void update(const RobotModel& model, RobotData& data, const Vector7d& q, const Vector7d& dq);

// Only the kinematics: q, flange, position, rotation and J (for inverse kinematics, where the
// dynamics would triple the cost). The other fields keep their previous values.
void update_kinematics(const RobotModel& model, RobotData& data, const Vector7d& q);

// Only the operational-space part: from data.A, b, g, J, Jdot_dq compute A_llt, Ainv_JT,
// Lambda_inv, Lambda, Jbar, mu, p, N. update() calls it; exposed so that another dynamics
// implementation (KDL in the tests/benchmark) can share exactly the same step.
void update_operational_space(const RobotModel& model, RobotData& data);

}  // namespace robus::control
