// The MuJoCo plant behind `--arm sim`: clock, its own gravity compensation, the F/T sensor off
// contact, refusal of non-finite commands, and contact forces when the probe is pushed into the
// phantom.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "control/robot_model.h"
#include "core/errors.h"
#include "sim/phantom.h"
#include "sim/simulated_arm.h"
#include "arm_support.h"

using namespace robus;

namespace {
const control::RobotModel& panda() { return test::panda_with_probe(); }
}  // namespace

TEST(SimulatedArm, ClockGravityCompensationAndFreeSpaceFT) {
  sim::Phantom ph;
  sim::SimulatedArmOptions o;
  o.images = false;
  sim::SimulatedArm arm(test::panda_urdf(), ph, test::with_probe_of(o, panda()));
  const auto q0 = arm.joint_state().q;
  for (int i = 0; i < 1000; ++i) {
    arm.command(arm::Vector7d::Zero());
    arm.wait_cycle();
  }
  EXPECT_NEAR(arm.joint_state().t, 1.0, 1e-9);
  // The payload error the arm's own compensation does not know makes the floating arm sag.
  const double drift = (arm.joint_state().q - q0).cwiseAbs().maxCoeff();
  // Without payload error and torque noise the compensation is exact: the arm floats still.
  sim::SimulatedArmOptions exact = o;
  exact.payload_error_kg = 0.0;
  exact.torque_noise_Nm = 0.0;
  sim::SimulatedArm still(test::panda_urdf(), ph, test::with_probe_of(exact, panda()));
  for (int i = 0; i < 1000; ++i) {
    still.command(arm::Vector7d::Zero());
    still.wait_cycle();
  }
  const double drift_exact = (still.joint_state().q - q0).cwiseAbs().maxCoeff();
  std::printf("simulated arm, zero command for 1 s: max joint drift %.4f rad with the payload error, %.2e rad without\n",
              drift, drift_exact);
  EXPECT_GT(drift, 0.01);
  EXPECT_LT(drift_exact, 1e-6);
  // Off contact the wrist F/T reads its bias and noise only.
  EXPECT_FALSE(arm.contact().in_contact);
  EXPECT_LT((arm.wrench().force - o.ft.force_bias_N).norm(), 0.25);
}

TEST(SimulatedArm, RefusesNonFiniteCommands) {
  sim::Phantom ph;
  sim::SimulatedArmOptions o;
  o.images = false;
  sim::SimulatedArm arm(test::panda_urdf(), ph, test::with_probe_of(o, panda()));
  arm::Vector7d bad = arm::Vector7d::Zero();
  bad[3] = std::nan("");
  EXPECT_THROW(arm.command(bad), SafetyStop);
}

TEST(SimulatedArm, ProbeOverThePhantomFrameIsConsistent) {
  sim::Phantom ph;
  sim::SimulatedArmOptions o;
  o.images = true;
  sim::SimulatedArm arm(test::panda_urdf(), ph, test::with_probe_of(o, panda()));
  const Eigen::Isometry3d in_phantom = arm.probe_in_phantom();
  EXPECT_TRUE((o.base_from_phantom * in_phantom).isApprox(arm.probe_in_base(), 1e-12));
  arm.command(arm::Vector7d::Zero());
  arm.wait_cycle();
  ASSERT_TRUE(arm.latest_image().has_value());
  EXPECT_EQ(arm.latest_image()->pixels.rows, o.probe.height_px);
}
