// The unified motion/force law on a decoupled plant (a rigid end effector of mass m pressing
// on a spring wall through a friction contact): motion tracking in motion space, force tracking
// in force space, and the paper's force modulation letting the probe slide past a drag.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "control/unified_controller.h"

using namespace robus::control;

namespace {

struct Plant {
  double mass = 2.0;        // kg, Lambda = mass I (rotation: inertia 0.02)
  double inertia = 0.02;
  double k_wall = 2000.0;   // N/m, the wall is y <= 0
  double mu = 0.05;         // gel friction
  double kappa = 12000.0;   // N/m^2: drag grows with indentation squared (the phantom's plough)
  Eigen::Vector3d x = Eigen::Vector3d(0, 0.01, 0), v = Eigen::Vector3d::Zero();
  Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  Eigen::Vector3d w = Eigen::Vector3d::Zero();

  // Force the end effector applies on the wall (its task force F_s).
  Eigen::Vector3d contact_force() const {
    const double d = -x.y();
    if (d <= 0) return Eigen::Vector3d::Zero();
    const double fn = k_wall * d;
    Eigen::Vector3d f(0, -fn, 0);
    const Eigen::Vector3d vt(v.x(), 0, v.z());
    if (vt.norm() > 1e-6) f += (mu * fn + kappa * d * d) * vt.normalized() * std::tanh(vt.norm() / 1e-4);
    return f;
  }

  void step(const Vector6d& F, double dt) {
    const Eigen::Vector3d a = (F.head<3>() - contact_force()) / mass;
    v += a * dt;
    x += v * dt;
    w += F.tail<3>() / inertia * dt;
    R = Eigen::AngleAxisd(w.norm() * dt, w.norm() > 0 ? w.normalized() : Eigen::Vector3d::UnitX()) * R;
  }

  TaskState state() const {
    TaskState s;
    s.position = x;
    s.rotation = R;
    s.velocity << v, w;
    s.sensed_force = contact_force();
    s.lambda.setIdentity();
    s.lambda.topLeftCorner<3, 3>() *= mass;
    s.lambda.bottomRightCorner<3, 3>() *= inertia;
    s.jacobian.setZero();
    s.jacobian.leftCols<6>().setIdentity();
    return s;
  }
};

}  // namespace

TEST(UnifiedController, TaskSpecificationFromTheContactDirection) {
  const auto s = contact_specification(Eigen::Vector3d(0, -2, 0));
  EXPECT_TRUE((s.omega_f + s.omega_m).isApprox(Matrix6d::Identity()));
  EXPECT_NEAR(s.omega_f(1, 1), 1.0, 1e-15);
  EXPECT_TRUE((s.omega_f.bottomRightCorner<3, 3>().isZero()));  // rotation always in motion space
  EXPECT_TRUE((s.omega_f * s.omega_f).isApprox(s.omega_f));
  EXPECT_TRUE(free_space_specification().omega_f.isZero());
}

TEST(UnifiedController, ForceModulationFollowsThePaper) {
  ForceModulation m{100.0, 3.0};
  EXPECT_DOUBLE_EQ(m.modulate(15.0, 0.0), 15.0);
  const double e = 0.01, alpha = 1.0 - std::exp(-100.0 * e);
  EXPECT_NEAR(m.modulate(15.0, e), alpha * 3.0 + (1 - alpha) * 15.0, 1e-12);
  EXPECT_NEAR(m.modulate(15.0, 1.0), 3.0, 1e-9);
  ForceModulation off{0.0, 3.0};
  EXPECT_DOUBLE_EQ(off.modulate(15.0, 0.5), 15.0);
}

TEST(UnifiedController, RotationErrorIsTheAxisAngleOfTheOffset) {
  const Eigen::Matrix3d Rd = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Vector3d d(0.01, -0.02, 0.005);
  const Eigen::Matrix3d R = Eigen::AngleAxisd(d.norm(), d.normalized()) * Rd;
  EXPECT_NEAR((rotation_error(R, Rd) - d).norm(), 0.0, 1e-12);
}

TEST(UnifiedController, TracksMotionInFreeSpaceAndForceInContact) {
  Plant plant;
  UnifiedController ctl;
  TaskGoal goal;
  goal.position = Eigen::Vector3d(0.02, 0.005, -0.01);
  goal.rotation = Eigen::AngleAxisd(0.2, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const double dt = 1e-3;
  for (int i = 0; i < 1500; ++i) plant.step(ctl.compute(plant.state(), goal, free_space_specification(), dt).task_force, dt);
  EXPECT_LT((plant.x - goal.position).norm(), 1e-4);
  EXPECT_LT(rotation_error(plant.R, goal.rotation).norm(), 1e-4);

  // Contact: push 15 N into the wall (n = -y) while the goal slides along x at 10 mm/s.
  const auto spec = contact_specification(Eigen::Vector3d(0, -1, 0));
  goal.force_N = 15.0;
  ctl.modulation().beta = 0.0;
  double f_err = 0.0, p_err = 0.0;
  int n = 0;
  for (int i = 0; i < 4000; ++i) {
    goal.position.x() = 0.02 + 0.01 * i * dt;
    const auto& out = ctl.compute(plant.state(), goal, spec, dt);
    plant.step(out.task_force, dt);
    if (i >= 2000) {
      f_err += std::abs(plant.contact_force().y() + 15.0);
      p_err += std::abs(plant.x.x() - goal.position.x());
      ++n;
    }
  }
  std::printf("contact sliding at 10 mm/s: mean normal force error %.3f N, mean position error %.3f mm\n",
              f_err / n, p_err / n * 1e3);
  EXPECT_LT(f_err / n, 0.3);
  // The law damps the absolute velocity (-K_v xdot), so a PD tracking a moving goal against a
  // drag lags by (drag + m K_v v) / (m K_p); the plant's drag at 15 N is mu F + kappa delta^2.
  const double delta = 15.0 / plant.k_wall;
  const double lag = (plant.mu * 15.0 + plant.kappa * delta * delta + plant.mass * 40.0 * 0.01) / (plant.mass * 400.0);
  EXPECT_NEAR(p_err / n, lag, 0.1 * lag);
}

TEST(UnifiedController, ForceModulationReducesDragInducedLag) {
  // Step the goal 20 mm along the wall at 15 N: with modulation the force drops while the
  // probe lags, the indentation-dependent drag drops with it, and the probe gets there sooner.
  double final_err[2], mean_force_sliding[2];
  for (int k = 0; k < 2; ++k) {
    Plant plant;
    plant.x = Eigen::Vector3d(0, -0.0075, 0);
    UnifiedController ctl;
    ctl.modulation().beta = k == 0 ? 0.0 : 300.0;
    TaskGoal goal;
    goal.position = Eigen::Vector3d(0, -0.0075, 0);
    goal.force_N = 15.0;
    const auto spec = contact_specification(Eigen::Vector3d(0, -1, 0));
    const double dt = 1e-3;
    for (int i = 0; i < 500; ++i) plant.step(ctl.compute(plant.state(), goal, spec, dt).task_force, dt);
    goal.position.x() = 0.02;
    double fsum = 0.0;
    for (int i = 0; i < 300; ++i) {
      plant.step(ctl.compute(plant.state(), goal, spec, dt).task_force, dt);
      fsum += -plant.contact_force().y();
    }
    final_err[k] = std::abs(plant.x.x() - 0.02);
    mean_force_sliding[k] = fsum / 300;
  }
  std::printf("force modulation: error after 0.3 s %.2f mm (beta 0) vs %.2f mm (beta 300); mean force %.1f vs %.1f N\n",
              final_err[0] * 1e3, final_err[1] * 1e3, mean_force_sliding[0], mean_force_sliding[1]);
  EXPECT_LT(final_err[1], final_err[0]);
  EXPECT_LT(mean_force_sliding[1], mean_force_sliding[0]);
}

TEST(UnifiedController, ContactDragFeedForwardIsTheBoundedShareOfTheTangentialForce) {
  const Eigen::Vector3d n(0, -1, 0);
  // 10 N into the wall, 3 N of drag along x: all of it (under 0.4 x 10 N), or half of it.
  EXPECT_NEAR((contact_drag_feedforward(Eigen::Vector3d(3, -10, 0), n, 1.0, 0.4) - Eigen::Vector3d(3, 0, 0)).norm(), 0.0,
              1e-12);
  EXPECT_NEAR(contact_drag_feedforward(Eigen::Vector3d(3, -10, 0), n, 0.5, 0.4).x(), 1.5, 1e-12);
  // 10 N of drag at 10 N normal: bounded to 4 N along the drag.
  const Eigen::Vector3d bounded = contact_drag_feedforward(Eigen::Vector3d(6, -10, 8), n, 1.0, 0.4);
  EXPECT_NEAR(bounded.norm(), 4.0, 1e-12);
  EXPECT_NEAR(bounded.x() / bounded.z(), 6.0 / 8.0, 1e-12);
  EXPECT_NEAR(bounded.y(), 0.0, 1e-12);
  // Pulling on the surface (no normal push): nothing.
  EXPECT_EQ(contact_drag_feedforward(Eigen::Vector3d(3, 2, 0), n, 1.0, 0.4).norm(), 0.0);
}

TEST(UnifiedController, ContactDragFeedForwardRemovesTheDragFromTheLag) {
  // The sliding contact of TracksMotionInFreeSpaceAndForceInContact: with the drag fed forward
  // the probe lags by the law's own m K_v v / (m K_p) only, not by the drag over m K_p too.
  double mean_lag[2];
  for (int k = 0; k < 2; ++k) {
    Plant plant;
    plant.x = Eigen::Vector3d(0.02, -0.0075, 0);
    ControllerGains gains;
    gains.contact_drag_feedforward = k == 0 ? 0.0 : 1.0;
    UnifiedController ctl(gains);
    ctl.modulation().beta = 0.0;
    TaskGoal goal;
    goal.position = plant.x;
    goal.force_N = 15.0;
    const auto spec = contact_specification(Eigen::Vector3d(0, -1, 0));
    const double dt = 1e-3;
    double sum = 0.0;
    int n = 0;
    for (int i = 0; i < 4000; ++i) {
      goal.position.x() = 0.02 + 0.01 * i * dt;
      plant.step(ctl.compute(plant.state(), goal, spec, dt).task_force, dt);
      if (i >= 2000) {
        sum += goal.position.x() - plant.x.x();
        ++n;
      }
    }
    mean_lag[k] = sum / n;
  }
  const Plant plant;
  const double delta = 15.0 / plant.k_wall, drag = plant.mu * 15.0 + plant.kappa * delta * delta;
  const double law_lag = 40.0 * 0.01 / 400.0;  // K_v v / K_p (m)
  std::printf("sliding at 10 mm/s: lag %.3f mm (the paper's law), %.3f mm (drag fed forward)\n", mean_lag[0] * 1e3,
              mean_lag[1] * 1e3);
  EXPECT_NEAR(mean_lag[0], law_lag + drag / (plant.mass * 400.0), 0.1 * mean_lag[0]);
  EXPECT_NEAR(mean_lag[1], law_lag, 0.1 * law_lag);
}
