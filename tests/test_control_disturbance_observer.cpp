// The joint friction models (lib/robot/joint_friction.h), the simulated plant's friction,
// latency and payload, and the momentum disturbance observer (lib/control/disturbance_observer.h)
// against the plant: what it estimates for a payload the models do not know, and that it leaves
// the contact wrench to the force controller.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "control/disturbance_observer.h"
#include "control/robot_model.h"
#include "robot/joint_friction.h"
#include "sim/phantom.h"
#include "sim/simulated_arm.h"
#include "arm_support.h"

using namespace robus;

namespace {

const control::RobotModel& panda() { return test::panda_with_probe(); }

control::Vector7d efforts() {
  control::Vector7d e;
  for (int i = 0; i < 7; ++i) e[i] = panda().joint_limits()[i].effort;
  return e;
}

// Hold the start posture with a joint PD on the simulated arm for `seconds`, the observer
// watching; returns the observer's last output.
control::DisturbanceCompensationOutput hold_and_observe(sim::SimulatedArm& arm, double seconds,
                                                        const Eigen::Vector3d& tool_com_m) {
  control::DisturbanceCompensationOptions o;
  o.tool_com_m = tool_com_m;
  o.disturbance_observer = false;  // observe only: the PD holds
  o.friction_compensation = false;
  control::DisturbanceCompensation observer(o, efforts());
  control::RobotData d = panda().make_data();
  const control::Vector7d q0 = arm.joint_state().q;
  control::Vector7d last = control::Vector7d::Zero();
  const int cycles = static_cast<int>(seconds / arm.cycle_s());
  for (int k = 0; k < cycles; ++k) {
    const arm::JointState js = arm.joint_state();
    control::update(panda(), d, js.q, js.dq);
    observer.update(d, last, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), false, arm.cycle_s());
    last = -50.0 * (js.q - q0) - 2.0 * js.dq;
    arm.command(last);
    arm.wait_cycle();
  }
  return observer.output();
}

}  // namespace

TEST(JointFriction, GazSigmoidOfThePandaIsZeroAtRestAndSaturatesAtItsAmplitude) {
  const robot::JointFrictionParameters p = robot::JointFrictionParameters::panda_identified();
  const robot::JointVector at_rest = robot::joint_friction_torque(p, robot::JointVector::Zero());
  EXPECT_LT(at_rest.cwiseAbs().maxCoeff(), 1e-12);
  // Far beyond the transition the two sides differ by the amplitude phi1.
  const robot::JointVector fast = robot::joint_friction_torque(p, robot::JointVector::Constant(5.0));
  const robot::JointVector back = robot::joint_friction_torque(p, robot::JointVector::Constant(-5.0));
  for (int i = 0; i < 7; ++i) {
    EXPECT_NEAR(fast[i] - back[i], p.phi1[i], 0.02 * p.phi1[i]) << "joint " << i + 1;
    EXPECT_GT(fast[i], 0.0);
    EXPECT_LT(back[i], 0.0);
  }
  // Joint 4, the largest amplitude (1.2794 N m): at 0.1 rad/s, 1.2794 (s(5.5903 * 0.136194) - s(5.5903 * 0.036194)).
  const double expected = 1.2794 / (1 + std::exp(-5.5903 * 0.136194)) - 1.2794 / (1 + std::exp(-5.5903 * 0.036194));
  EXPECT_NEAR(robot::joint_friction_torque(p, robot::JointVector::Constant(0.1))[3], expected, 1e-12);
}

TEST(JointFriction, StribeckBreaksAwayAtTheStaticLevelAndTendsToCoulombPlusViscous) {
  robot::JointFrictionParameters p;
  ASSERT_TRUE(robot::parse_joint_friction_model("stribeck", p));
  p.coulomb_Nm.setConstant(0.4);
  p.static_Nm.setConstant(0.6);
  p.stribeck_velocity_rad_per_s.setConstant(0.05);
  p.viscous_Nms.setConstant(0.2);
  // Just past the smoothing: about the static level; at 1 rad/s: Coulomb + viscous.
  EXPECT_NEAR(robot::joint_friction_torque(p, robot::JointVector::Constant(0.01))[0], 0.6 * std::exp(-0.04) + 0.4 * (1 - std::exp(-0.04)) + 0.002, 2e-3);
  EXPECT_NEAR(robot::joint_friction_torque(p, robot::JointVector::Constant(1.0))[2], 0.4 + 0.2, 1e-6);
  EXPECT_NEAR(robot::joint_friction_torque(p, robot::JointVector::Constant(-1.0))[6], -0.6, 1e-6);
  EXPECT_FALSE(robot::parse_joint_friction_model("lugre", p));
}

// A 1 kg payload the arm's gravity model does not carry: the residual at rest is its weight's
// joint torque J_v(c)^T (m g) within 10 % after 3 s (no stiction: joint friction 0).
TEST(DisturbanceObserver, EstimatesTheWeightOfAnUnknownPayloadAtRest) {
  const sim::Phantom ph;
  sim::SimulatedArmOptions o;
  o.images = false;
  o.payload_error_kg = 1.0;
  o.joint_friction.setZero();
  o.torque_noise_Nm = 0.0;
  sim::SimulatedArm arm(test::panda_urdf(), ph, test::with_probe_of(o, panda()));
  // The payload's centre: 0.05 m along the last link's z, i.e. 0.107 - 0.05 m behind the flange.
  const Eigen::Vector3d c_flange = panda().flange_offset().inverse() * o.payload_offset_m;
  const control::DisturbanceCompensationOutput out = hold_and_observe(arm, 3.0, c_flange);
  control::RobotData d = panda().make_data();
  control::update(panda(), d, arm.joint_state().q, arm.joint_state().dq);
  const control::Vector7d expected =
      control::flange_point_jacobian(d, c_flange).transpose() * Eigen::Vector3d(0, 0, -9.81 * 1.0);
  std::printf("payload 1 kg: residual joint 2 %.3f, joint 4 %.3f N m, its weight %.3f, %.3f N m; estimate %.3f kg\n",
              out.residual[1], out.residual[3], expected[1], expected[3], out.payload_estimate_kg);
  ASSERT_GT(expected.cwiseAbs().maxCoeff(), 0.5);
  EXPECT_NEAR(out.payload_estimate_kg, 1.0, 0.1);
  EXPECT_LT((out.residual - expected).cwiseAbs().maxCoeff(), 0.1 * expected.cwiseAbs().maxCoeff());
}

// The contact wrench explained by the F/T is not a disturbance: with a force pressing on the
// probe (the sensed force reported as it is), the residual stays at the payload's alone.
TEST(DisturbanceObserver, LeavesTheSensedContactWrenchToTheForceController) {
  control::DisturbanceCompensationOptions o;
  o.friction_compensation = false;
  control::DisturbanceCompensation observer(o, efforts());
  control::RobotData d = panda().make_data();
  control::Vector7d q;
  q << 0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785;
  control::update(panda(), d, q, control::Vector7d::Zero());
  // At rest, the motors hold the probe against 15 N of tissue below it: u = -J^T (-f) ... the
  // motors apply J^T f so that the arm stays still (A ddq + b = u + J^T (-f) = 0).
  const Eigen::Vector3d f_on_tissue(0.0, 0.0, -15.0), m_on_tissue(0.1, -0.05, 0.0);
  const control::Vector7d u = d.J.topRows<3>().transpose() * f_on_tissue + d.J.bottomRows<3>().transpose() * m_on_tissue;
  for (int k = 0; k < 2000; ++k) observer.update(d, u, f_on_tissue, m_on_tissue, false, 1e-3);
  EXPECT_LT(observer.output().residual.cwiseAbs().maxCoeff(), 1e-6);
  EXPECT_LT(observer.output().torque.cwiseAbs().maxCoeff(), 1e-6);
  // The same force unexplained (the F/T reading zero) is a disturbance of J^T (-f).
  control::DisturbanceCompensation blind(o, efforts());
  for (int k = 0; k < 2000; ++k) blind.update(d, u, Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero(), false, 1e-3);
  EXPECT_LT((blind.output().residual + u).cwiseAbs().maxCoeff(), 1e-3);
}

// The command reaches the motors N cycles late: a step of torque on joint 7 moves it first
// after N + 1 cycles.
TEST(SimulatedArmPlant, CommandLatencyDelaysTheTorqueByItsCycles) {
  const sim::Phantom ph;
  for (int latency : {0, 1, 2}) {
    sim::SimulatedArmOptions o;
    o.images = false;
    o.payload_error_kg = 0.0;
    o.torque_noise_Nm = 0.0;
    o.joint_friction.setZero();
    o.command_latency_cycles = latency;
    sim::SimulatedArm arm(test::panda_urdf(), ph, test::with_probe_of(o, panda()));
    arm::Vector7d tau = arm::Vector7d::Zero();
    tau[6] = 1.0;
    int first_moving = -1;
    for (int k = 0; k < 6 && first_moving < 0; ++k) {
      arm.command(tau);
      arm.wait_cycle();
      if (std::abs(arm.joint_state().dq[6]) > 1e-6) first_moving = k;
    }
    EXPECT_EQ(first_moving, latency) << "latency " << latency;
  }
}

// The identified sigmoid in the plant: a joint driven at constant torque settles where the
// friction lets it (0.05 N m on joint 7, against its 0.565 N m amplitude).
TEST(SimulatedArmPlant, IdentifiedFrictionResistsTheMotion) {
  const sim::Phantom ph;
  sim::SimulatedArmOptions o;
  o.images = false;
  o.payload_error_kg = 0.0;
  o.torque_noise_Nm = 0.0;
  o.joint_friction.setZero();
  o.joint_damping = 0.0;
  sim::SimulatedArmOptions honest = o;
  honest.friction = robot::JointFrictionParameters::panda_identified();
  double speed[2] = {0, 0};
  int k = 0;
  for (const sim::SimulatedArmOptions& opt : {o, honest}) {
    sim::SimulatedArm arm(test::panda_urdf(), ph, test::with_probe_of(opt, panda()));
    arm::Vector7d tau = arm::Vector7d::Zero();
    tau[6] = 0.05;
    for (int c = 0; c < 300; ++c) {
      arm.command(tau);
      arm.wait_cycle();
    }
    speed[k++] = arm.joint_state().dq[6];
  }
  std::printf("joint 7 after 0.3 s of 0.05 N m: %.3f rad/s without friction, %.4f rad/s with the identified one\n",
              speed[0], speed[1]);
  // The sigmoid's slope at rest (phi1 phi2 / 4 = 1.46 N m s/rad on joint 7) holds it to a
  // crawl, a small fraction of the frictionless speed.
  EXPECT_GT(std::abs(speed[0]), 0.5);
  EXPECT_LT(std::abs(speed[1]), 0.1 * std::abs(speed[0]));
}
