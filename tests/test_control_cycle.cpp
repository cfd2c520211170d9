// The 1 kHz control cycle allocates nothing: robot-model update, the unified law, the
// trajectory generator, the streaming POD estimator and (in simulation) the tissue contact.
#include <gtest/gtest.h>

#include "allocation_counter.h"
#include "control/robot_model.h"
#include "control/trajectory_generator.h"
#include "control/unified_controller.h"
#include "force/contact_direction.h"
#include "sim/phantom.h"
#include "sim/tissue_contact.h"

using namespace robus;

TEST(ControlCycle, AllocatesNothing) {
  Eigen::Isometry3d tool = Eigen::Isometry3d::Identity();
  tool.translation() = Eigen::Vector3d(0, 0, 0.18);
  auto model = control::RobotModel::from_urdf_file(ROBUS_EXAMPLES_DIR "/robots/panda_arm.urdf", tool);
  auto data = model.make_data();
  control::UnifiedController ctl;
  control::JerkLimitedFilter<3> otg(1e-3);
  ASSERT_FALSE(control::is_error(otg.set_limits(Eigen::Vector3d::Constant(0.1), Eigen::Vector3d::Constant(1.0), Eigen::Vector3d::Constant(20.0))));
  ASSERT_FALSE(control::is_error(otg.reset(Eigen::Vector3d::Zero())));
  force::ContactDirectionEstimator pod({100});
  sim::Phantom ph;
  sim::TissueContact contact(ph);
  control::Vector7d q;
  q << 0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.785;
  control::Vector7d dq = control::Vector7d::Constant(0.1);
  control::TaskGoal goal;
  goal.force_N = 15.0;
  const auto spec = control::contact_specification(Eigen::Vector3d(0, 0, -1));
  // Warm up (first calls may size internal buffers), then count.
  for (int i = 0; i < 10; ++i) control::update(model, data, q, dq);
  robus::test::AllocationCounter counter;
  for (int i = 0; i < 2000; ++i) {
    q[0] += 1e-5;
    control::update(model, data, q, dq);
    const auto& e = pod.update(Eigen::Vector3d(0.1, 0.2, -15.0 - 0.001 * i));
    otg.update(Eigen::Vector3d(0.01 * i * 1e-3, 0.0, 0.0));
    const control::TaskState s = control::task_state(data, q, dq, -15.0 * e.n);
    goal.position = otg.position();
    const auto& out = ctl.compute(s, goal, spec, 1e-3);
    ASSERT_TRUE(out.torque.allFinite());
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = ph.skin_point(0.0, -0.05) - Eigen::Vector3d(0, 0.005, 0);
    contact.step(pose, 1e-3);
  }
  EXPECT_EQ(counter.count(), 0u);
}
