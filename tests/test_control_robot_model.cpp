// Robot model of the operational-space controller: MuJoCo-based quantities against finite
// differences, their definitions and KDL (a second, independent implementation).
#include "control/robot_model.h"

#include <gtest/gtest.h>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>
#include <mujoco/mujoco.h>

#include <Eigen/Eigenvalues>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <new>
#include <random>
#include <sstream>
#include <stdexcept>

// No allocation-counting test here: tests/test_control_trajectory_generator.cpp already replaces
// the global operator new in this binary (a second replacement would not link). update() is
// allocation-free by construction (fixed-size Eigen types, MuJoCo's mjData arena).

namespace {

using namespace robus::control;

const std::string kPanda = ROBUS_EXAMPLES_DIR "/robots/panda_arm.urdf";

std::string readFile(const std::string& path) {
  std::ifstream in(path);
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

Eigen::Isometry3d testTool() {
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(0.1, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  t.translation() = Eigen::Vector3d(0.01, -0.02, 0.12);
  return t;
}

// Random joint states inside the limits (deterministic).
std::vector<std::pair<Vector7d, Vector7d>> states(const RobotModel& model, int n) {
  std::mt19937 rng(1234);
  std::vector<std::pair<Vector7d, Vector7d>> out;
  for (int k = 0; k < n; ++k) {
    Vector7d q, dq;
    for (int i = 0; i < kDof; ++i) {
      const auto& l = model.joint_limits()[i];
      std::uniform_real_distribution<double> u(l.lower + 0.05, l.upper - 0.05);
      std::uniform_real_distribution<double> v(-l.velocity, l.velocity);
      q[i] = u(rng);
      dq[i] = v(rng);
    }
    out.emplace_back(q, dq);
  }
  return out;
}

// Rotation vector of R (log map).
Eigen::Vector3d logRot(const Eigen::Matrix3d& r) {
  const Eigen::AngleAxisd aa(r);
  return aa.angle() * aa.axis();
}

struct Kdl {
  KDL::Chain chain;
  std::unique_ptr<KDL::ChainDynParam> dyn;
  std::unique_ptr<KDL::ChainJntToJacSolver> jac;
  std::unique_ptr<KDL::ChainFkSolverPos_recursive> fk;
  std::unique_ptr<KDL::ChainJntToJacDotSolver> jacdot;

  Kdl(const std::string& path, const std::string& base, const std::string& tip,
      const Eigen::Isometry3d& tool) {
    KDL::Tree tree;
    if (!kdl_parser::treeFromFile(path, tree)) throw std::runtime_error("kdl_parser failed");
    if (!tree.getChain(base, tip, chain)) throw std::runtime_error("KDL getChain failed");
    const Eigen::Matrix3d& r = tool.linear();
    KDL::Frame f(KDL::Rotation(r(0, 0), r(0, 1), r(0, 2), r(1, 0), r(1, 1), r(1, 2), r(2, 0),
                               r(2, 1), r(2, 2)),
                 KDL::Vector(tool.translation().x(), tool.translation().y(),
                             tool.translation().z()));
    chain.addSegment(KDL::Segment("probe", KDL::Joint(KDL::Joint::None), f));
    dyn = std::make_unique<KDL::ChainDynParam>(chain, KDL::Vector(0, 0, -9.81));
    jac = std::make_unique<KDL::ChainJntToJacSolver>(chain);
    fk = std::make_unique<KDL::ChainFkSolverPos_recursive>(chain);
    jacdot = std::make_unique<KDL::ChainJntToJacDotSolver>(chain);
  }
};

KDL::JntArray toKdl(const Vector7d& v) {
  KDL::JntArray a(kDof);
  a.data = v;
  return a;
}

class RobotModelPanda : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    model_ = new RobotModel(RobotModel::from_urdf_file(kPanda, testTool()));
  }
  static void TearDownTestSuite() {
    delete model_;
    model_ = nullptr;
  }
  static RobotModel* model_;
};
RobotModel* RobotModelPanda::model_ = nullptr;

TEST_F(RobotModelPanda, ChainAndLimitsMatchThePublishedPanda) {
  const RobotModel& m = *model_;
  EXPECT_EQ(m.base_link(), "panda_link0");
  EXPECT_EQ(m.tip_link(), "panda_link8");
  EXPECT_EQ(m.last_moving_link(), "panda_link7");
  EXPECT_NEAR(m.flange_offset().translation().z(), 0.107, 1e-15);
  const double qmax[7] = {2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973};
  const double qmin[7] = {-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973};
  const double vmax[7] = {2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61};
  const double emax[7] = {87, 87, 87, 87, 12, 12, 12};
  for (int i = 0; i < kDof; ++i) {
    const auto& l = m.joint_limits()[i];
    EXPECT_EQ(l.name, "panda_joint" + std::to_string(i + 1));
    EXPECT_FALSE(l.continuous);
    EXPECT_DOUBLE_EQ(l.lower, qmin[i]);
    EXPECT_DOUBLE_EQ(l.upper, qmax[i]);
    EXPECT_DOUBLE_EQ(l.velocity, vmax[i]);
    EXPECT_DOUBLE_EQ(l.effort, emax[i]);
  }
}

TEST_F(RobotModelPanda, JacobianMatchesFiniteDifferencesOfThePose) {
  RobotData d = model_->make_data(), dp = model_->make_data(), dm = model_->make_data();
  const double h = 1e-6;
  double max_err = 0;
  for (const auto& [q, dq] : states(*model_, 20)) {
    update(*model_, d, q, dq);
    for (int i = 0; i < kDof; ++i) {
      Vector7d qp = q, qm = q;
      qp[i] += h;
      qm[i] -= h;
      update(*model_, dp, qp, dq);
      update(*model_, dm, qm, dq);
      const Eigen::Vector3d v = (dp.position - dm.position) / (2 * h);
      const Eigen::Vector3d w = logRot(dp.rotation * dm.rotation.transpose()) / (2 * h);
      max_err = std::max(max_err, (v - d.J.col(i).head<3>()).cwiseAbs().maxCoeff());
      max_err = std::max(max_err, (w - d.J.col(i).tail<3>()).cwiseAbs().maxCoeff());
    }
  }
  RecordProperty("max_err", std::to_string(max_err));
  std::printf("J vs finite differences: max error %.3g\n", max_err);
  EXPECT_LT(max_err, 1e-6);
}

TEST_F(RobotModelPanda, JdotDqMatchesFiniteDifferencesAlongTheMotion) {
  RobotData d = model_->make_data(), dp = model_->make_data(), dm = model_->make_data();
  const double h = 1e-6;
  double max_err = 0;
  for (const auto& [q, dq] : states(*model_, 20)) {
    update(*model_, d, q, dq);
    update(*model_, dp, q + h * dq, dq);
    update(*model_, dm, q - h * dq, dq);
    const Vector6d fd = (dp.J * dq - dm.J * dq) / (2 * h);
    max_err = std::max(max_err, (fd - d.Jdot_dq).cwiseAbs().maxCoeff());
  }
  std::printf("Jdot dq vs finite differences: max error %.3g\n", max_err);
  EXPECT_LT(max_err, 1e-6);
}

// Largest differences between the model and KDL over random states.
struct KdlErrors {
  double A = 0, b = 0, g = 0, J = 0, position = 0, rotation = 0, Jdot_dq = 0;
};

// `dynamics` gives A, b, g; `kdl` the pose and Jacobians (the same chain unless the tree has
// masses off the chain to the flange, which MuJoCo fuses in and a KDL chain leaves out).
KdlErrors compareWithKdl(const RobotModel& model, Kdl& kdl, Kdl& dynamics, int n) {
  RobotData d = model.make_data();
  KdlErrors e;
  for (const auto& [q, dq] : states(model, n)) {
    update(model, d, q, dq);
    // A symmetric positive definite.
    EXPECT_LT((d.A - d.A.transpose()).cwiseAbs().maxCoeff(), 1e-12);
    EXPECT_GT(Eigen::SelfAdjointEigenSolver<Matrix7d>(d.A).eigenvalues().minCoeff(), 0.0);

    const KDL::JntArray kq = toKdl(q), kdq = toKdl(dq);
    KDL::JntSpaceInertiaMatrix ka(kDof);
    KDL::JntArray kc(kDof), kg(kDof);
    dynamics.dyn->JntToMass(kq, ka);
    dynamics.dyn->JntToCoriolis(kq, kdq, kc);
    dynamics.dyn->JntToGravity(kq, kg);
    KDL::Jacobian kj(kDof);
    kdl.jac->JntToJac(kq, kj);
    KDL::Frame kf;
    kdl.fk->JntToCart(kq, kf);
    KDL::Twist kjd;
    kdl.jacdot->JntToJacDot(KDL::JntArrayVel(kq, kdq), kjd);

    e.A = std::max(e.A, (d.A - ka.data).cwiseAbs().maxCoeff());
    e.b = std::max(e.b, (d.b - kc.data).cwiseAbs().maxCoeff());
    e.g = std::max(e.g, (d.g - kg.data).cwiseAbs().maxCoeff());
    e.J = std::max(e.J, (d.J - kj.data).cwiseAbs().maxCoeff());
    const Eigen::Vector3d kp(kf.p.x(), kf.p.y(), kf.p.z());
    Eigen::Matrix3d kr;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) kr(r, c) = kf.M(r, c);
    e.position = std::max(e.position, (d.position - kp).cwiseAbs().maxCoeff());
    e.rotation = std::max(e.rotation, (d.rotation - kr).cwiseAbs().maxCoeff());
    Vector6d kjdv;
    kjdv << kjd.vel.x(), kjd.vel.y(), kjd.vel.z(), kjd.rot.x(), kjd.rot.y(), kjd.rot.z();
    e.Jdot_dq = std::max(e.Jdot_dq, (d.Jdot_dq - kjdv).cwiseAbs().maxCoeff());
  }
  std::printf("vs KDL max errors: A %.3g  b %.3g  g %.3g  J %.3g  pos %.3g  rot %.3g  "
              "Jdot dq %.3g\n", e.A, e.b, e.g, e.J, e.position, e.rotation, e.Jdot_dq);
  return e;
}

void expectMatchesKdl(const KdlErrors& e) {
  EXPECT_LT(e.A, 1e-6);
  EXPECT_LT(e.b, 1e-6);
  EXPECT_LT(e.g, 1e-6);
  EXPECT_LT(e.J, 1e-9);
  EXPECT_LT(e.position, 1e-9);
  EXPECT_LT(e.rotation, 1e-9);
  EXPECT_LT(e.Jdot_dq, 1e-6);
}

TEST_F(RobotModelPanda, DynamicsAndKinematicsMatchKdl) {
  Kdl kdl(kPanda, "panda_link0", "panda_link8", testTool());
  ASSERT_EQ(kdl.chain.getNrOfJoints(), 7u);
  expectMatchesKdl(compareWithKdl(*model_, kdl, kdl, 30));
}

TEST_F(RobotModelPanda, OperationalSpaceQuantitiesSatisfyTheirDefinitions) {
  RobotData d = model_->make_data();
  double e_lam = 0, e_jn = 0, e_dyn = 0, e_idem = 0, e_mu = 0, e_p = 0;
  for (const auto& [q, dq] : states(*model_, 30)) {
    update(*model_, d, q, dq);
    ASSERT_FALSE(d.lambda_damped) << "rcond " << d.lambda_rcond;
    const Matrix7d Ainv = d.A.inverse();
    const Matrix6d lam_inv = d.J * Ainv * d.J.transpose();
    const Matrix6d lam = lam_inv.inverse();
    e_lam = std::max(e_lam, (d.Lambda * lam_inv - Matrix6d::Identity()).cwiseAbs().maxCoeff());
    const Matrix7x6d jbar = Ainv * d.J.transpose() * lam;
    e_mu = std::max(e_mu, (d.mu - (jbar.transpose() * d.b - lam * d.Jdot_dq)).norm() /
                              (1.0 + d.mu.norm()));
    e_p = std::max(e_p, (d.p - jbar.transpose() * d.g).norm() / (1.0 + d.p.norm()));
    e_jn = std::max(e_jn, (d.J * d.N).cwiseAbs().maxCoeff());
    // Null-space torques N^T tau produce no task acceleration: J A^-1 N^T = 0.
    e_dyn = std::max(e_dyn, (d.J * Ainv * d.N.transpose()).cwiseAbs().maxCoeff());
    e_idem = std::max(e_idem, (d.N * d.N - d.N).cwiseAbs().maxCoeff());
    // Jbar is a generalised inverse of J.
    EXPECT_LT((d.J * d.Jbar - Matrix6d::Identity()).cwiseAbs().maxCoeff(), 1e-9);
  }
  std::printf("op space: |Lambda Lambda^-1 - I| %.3g  |J N| %.3g  |J A^-1 N^T| %.3g  "
              "|N N - N| %.3g  mu rel %.3g  p rel %.3g\n",
              e_lam, e_jn, e_dyn, e_idem, e_mu, e_p);
  EXPECT_LT(e_lam, 1e-9);
  EXPECT_LT(e_jn, 1e-9);
  EXPECT_LT(e_dyn, 1e-9);
  EXPECT_LT(e_idem, 1e-9);
  EXPECT_LT(e_mu, 1e-9);
  EXPECT_LT(e_p, 1e-9);
}

TEST_F(RobotModelPanda, SingularConfigurationUsesTheDampedInverse) {
  RobotData d = model_->make_data();
  // Arm stretched straight up: joints 2, 4, 6 aligned -> J loses rank.
  Vector7d q = Vector7d::Zero();
  q[3] = -0.0698;  // joint 4 upper limit, nearly straight
  q[5] = 0.0;
  update(*model_, d, q, Vector7d::Zero());
  Vector7d qs = Vector7d::Zero();  // exactly straight (outside joint 4's range, fine for math)
  update(*model_, d, qs, Vector7d::Zero());
  EXPECT_TRUE(d.lambda_damped) << "rcond " << d.lambda_rcond;
  EXPECT_TRUE(d.Lambda.allFinite());
  EXPECT_TRUE(d.N.allFinite());
  EXPECT_TRUE(d.mu.allFinite());
}

// A second vendor's arm (examples/robots/iiwa14.urdf, a KUKA LBR iiwa 14 R820 written from its
// data sheet): the same code loads it once its flange is named (its tree has two leaves), its
// geometry and limits are the data sheet's, and its dynamics and kinematics match KDL's.
const std::string kIiwa = ROBUS_EXAMPLES_DIR "/robots/iiwa14.urdf";

RobotModelOptions iiwaFlange() {
  RobotModelOptions o;
  o.tip_link = "iiwa_link_ee";
  return o;
}

TEST(RobotModelIiwa14, TwoLeavesNeedTheFlangeNamed) {
  try {
    RobotModel::from_urdf_file(kIiwa);
    FAIL() << "guessed the flange of a tree with two leaves";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("name the flange link"), std::string::npos) << e.what();
  }
}

TEST(RobotModelIiwa14, ChainGeometryAndLimitsAreTheDataSheets) {
  const RobotModel m = RobotModel::from_urdf_file(kIiwa, Eigen::Isometry3d::Identity(), iiwaFlange());
  EXPECT_EQ(m.base_link(), "iiwa_link_0");
  EXPECT_EQ(m.tip_link(), "iiwa_link_ee");
  EXPECT_EQ(m.last_moving_link(), "iiwa_link_7");
  const double deg = M_PI / 180.0;
  const double qmax[7] = {170, 120, 170, 120, 170, 120, 175};
  const double vmax[7] = {85, 85, 100, 75, 130, 135, 135};
  const double emax[7] = {320, 320, 176, 176, 110, 40, 40};
  for (int i = 0; i < kDof; ++i) {
    const auto& l = m.joint_limits()[i];
    EXPECT_EQ(l.name, "iiwa_joint_" + std::to_string(i + 1));
    EXPECT_NEAR(l.upper, qmax[i] * deg, 1e-4);
    EXPECT_NEAR(l.lower, -qmax[i] * deg, 1e-4);
    EXPECT_NEAR(l.velocity, vmax[i] * deg, 1e-4);
    EXPECT_DOUBLE_EQ(l.effort, emax[i]);
  }
  // Standing straight up the flange is 0.36 + 0.42 + 0.40 + 0.126 m above the base, pointing up;
  // with A2 at 90 deg the arm lies along +x at the height of A2, and A4 at -90 deg then turns
  // the 0.40 + 0.126 m beyond A4 straight down.
  RobotData d = m.make_data();
  update_kinematics(m, d, Vector7d::Zero());
  EXPECT_LT((d.position - Eigen::Vector3d(0, 0, 1.306)).norm(), 1e-12);
  EXPECT_LT((d.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  Vector7d q = Vector7d::Zero();
  q[1] = M_PI / 2;
  update_kinematics(m, d, q);
  EXPECT_LT((d.position - Eigen::Vector3d(0.946, 0, 0.36)).norm(), 1e-12);
  q[3] = -M_PI / 2;
  update_kinematics(m, d, q);
  EXPECT_LT((d.position - Eigen::Vector3d(0.42, 0, 0.36 - 0.526)).norm(), 1e-12);
  EXPECT_LT((d.rotation.col(2) - Eigen::Vector3d(0, 0, -1)).norm(), 1e-12);
  // The masses sum to the data sheet's ~30 kg (MuJoCo drops the root link's 6 kg, welded to
  // the world; the marker bracket is fused into link 7).
  double moving = 0.0;
  for (int b = 0; b < m.mujoco()->nbody; ++b) moving += m.mujoco()->body_mass[b];
  EXPECT_NEAR(moving + 6.0, 29.75, 1e-9);
}

// The marker bracket's 0.15 kg hangs off link 7 beside the flange: MuJoCo fuses it into link 7,
// a KDL chain to the flange leaves it out. The chain to the bracket has every mass (the flange
// link has none), so it gives the dynamics; the chain to the flange gives the kinematics.
TEST(RobotModelIiwa14, DynamicsAndKinematicsMatchKdl) {
  const RobotModel m = RobotModel::from_urdf_file(kIiwa, testTool(), iiwaFlange());
  Kdl kdl(kIiwa, "iiwa_link_0", "iiwa_link_ee", testTool());
  Kdl dynamics(kIiwa, "iiwa_link_0", "iiwa_marker_bracket", Eigen::Isometry3d::Identity());
  ASSERT_EQ(kdl.chain.getNrOfJoints(), 7u);
  ASSERT_EQ(dynamics.chain.getNrOfJoints(), 7u);
  expectMatchesKdl(compareWithKdl(m, kdl, dynamics, 30));
  // Without the bracket the gravity torques would differ (by up to ~1 N m): it is in the model.
  const KdlErrors without = compareWithKdl(m, kdl, kdl, 5);
  EXPECT_GT(without.g, 0.1);
}

TEST(RobotModelRefusals, SixJointsIsRefused) {
  std::string text = readFile(kPanda);
  const std::string from = "<joint name=\"panda_joint7\" type=\"revolute\">";
  const size_t pos = text.find(from);
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, from.size(), "<joint name=\"panda_joint7\" type=\"fixed\">");
  try {
    RobotModel::from_urdf_string(text);
    FAIL() << "accepted a 6-joint URDF";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("has 6 revolute/continuous joints"), std::string::npos)
        << e.what();
  }
}

TEST(RobotModelRefusals, MissingInertialIsRefused) {
  std::string text = readFile(kPanda);
  const size_t link = text.find("<link name=\"panda_link5\">");
  ASSERT_NE(link, std::string::npos);
  const size_t a = text.find("<inertial>", link);
  const size_t b = text.find("</inertial>", a);
  text.erase(a, b + std::strlen("</inertial>") - a);
  try {
    RobotModel::from_urdf_string(text);
    FAIL() << "accepted a link without inertial";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("panda_link5"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("no <inertial>"), std::string::npos) << e.what();
  }
}

TEST(RobotModelRefusals, NonFiniteMassIsRefused) {
  std::string text = readFile(kPanda);
  const std::string from = "<mass value=\"2.74\" />";
  const size_t pos = text.find(from);
  ASSERT_NE(pos, std::string::npos);
  text.replace(pos, from.size(), "<mass value=\"nan\" />");
  EXPECT_THROW(RobotModel::from_urdf_string(text), std::invalid_argument);
}

TEST(RobotModelRefusals, GarbageIsRefused) {
  EXPECT_THROW(RobotModel::from_urdf_string("this is not <xml at all"), std::invalid_argument);
  EXPECT_THROW(RobotModel::from_urdf_string(""), std::invalid_argument);
  EXPECT_THROW(RobotModel::from_urdf_file("/nonexistent/robot.urdf"), std::invalid_argument);
}

TEST(RobotModelRefusals, NonFiniteToolIsRefused) {
  Eigen::Isometry3d tool = Eigen::Isometry3d::Identity();
  tool.translation().x() = std::nan("");
  EXPECT_THROW(RobotModel::from_urdf_file(kPanda, tool), std::invalid_argument);
}

TEST(RobotModelStrip, RemovesVisualAndCollisionOnly) {
  const std::string in =
      "<robot name=\"r\"><!-- <visual> --><link name=\"a\"><visual><geometry><mesh "
      "filename=\"package://x/y.obj\"/></geometry></visual><collision/><inertial/></link>"
      "<visualization/></robot>";
  const std::string out = RobotModel::strip_geometry(in);
  EXPECT_EQ(out, "<robot name=\"r\"><link name=\"a\"><inertial/></link><visualization/></robot>");
}

}  // namespace
