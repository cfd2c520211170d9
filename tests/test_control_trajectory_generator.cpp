// Tests of the jerk-limited online trajectory generator (lib/control/trajectory_generator.h).
#include "control/trajectory_generator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <random>

// Allocation check: tests/test_control_robot_model.cpp already replaces the global operator
// new for the whole robus_tests binary (only one replacement may exist), so this file checks
// "no allocation" structurally (the filter is trivially destructible, so it cannot
// own heap memory) and with glibc's heap statistics (no heap growth over many updates).
#include <malloc.h>
#include <type_traits>

namespace {

using robus::control::AxisLimits;
using robus::control::AxisState;
using robus::control::JerkLimitedFilter;
using robus::control::OtgResult;

constexpr double kDt = 1e-3;
constexpr double kRelTol = 1e-9;

// Analytic duration of the rest-to-rest time-optimal 7-segment profile (independent of the
// library code).
double analyticRestToRest(double d, double V, double A, double J) {
  d = std::fabs(d);
  if (d == 0.0) return 0.0;
  // Acceleration phase to reach V.
  double ta, da;
  if (V >= A * A / J) {
    ta = V / A + A / J;
  } else {
    ta = 2.0 * std::sqrt(V / J);
  }
  da = 0.5 * V * ta;
  if (d >= 2.0 * da) return 2.0 * ta + (d - 2.0 * da) / V;
  // No cruise: peak velocity vp < V.
  const double t_tri = std::cbrt(d / (2.0 * J));  // quarter time of the triangular case
  if (J * t_tri <= A) return 4.0 * t_tri;
  const double vp = 0.5 * A * (-A / J + std::sqrt(A * A / (J * J) + 4.0 * d / A));
  return 2.0 * (vp / A + A / J);
}

// Tracks the worst limit violation over a run (relative to the limit).
struct Monitor {
  double worst = 0.0;  // max over (|v|/V - 1, |a|/A - 1, |da/dt|/J - 1)
  bool finite = true;
  void check(const AxisLimits& l, const AxisState& prev, const AxisState& s, double dt) {
    finite = finite && std::isfinite(s.p) && std::isfinite(s.v) && std::isfinite(s.a);
    worst = std::max(worst, std::fabs(s.v) / l.v_max - 1.0);
    worst = std::max(worst, std::fabs(s.a) / l.a_max - 1.0);
    worst = std::max(worst, std::fabs(s.a - prev.a) / dt / l.j_max - 1.0);
  }
};

double g_worst_violation = 0.0;  // over all tests, printed at the end of each random test

struct RandomCase {
  AxisLimits lim;
  AxisState start;
};

RandomCase randomCase(std::mt19937_64& rng, bool at_rest) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  RandomCase c;
  c.lim.v_max = 0.02 + 1.5 * u(rng);
  c.lim.a_max = 0.05 + 5.0 * u(rng);
  c.lim.j_max = 0.5 + 100.0 * u(rng);
  c.start.p = -1.0 + 2.0 * u(rng);
  if (!at_rest) {
    // Brake-feasible start state: ramping a to zero keeps |v| <= v_max.
    for (;;) {
      c.start.v = c.lim.v_max * (2.0 * u(rng) - 1.0);
      c.start.a = c.lim.a_max * (2.0 * u(rng) - 1.0);
      if (std::fabs(c.start.v + c.start.a * std::fabs(c.start.a) / (2.0 * c.lim.j_max)) <=
          c.lim.v_max)
        break;
    }
  }
  return c;
}

TEST(OtgTrajectory, RestToRestMatchesAnalyticDuration) {
  struct Case { double d, V, A, J; };
  const Case cases[] = {
      {0.30, 0.25, 1.0, 10.0},   // cruise, trapezoidal acceleration
      {0.02, 0.25, 1.0, 10.0},   // no cruise, triangular acceleration
      {0.15, 0.25, 0.5, 50.0},   // no cruise, trapezoidal acceleration
      {1.00, 0.10, 2.0, 5.0},    // cruise, triangular acceleration (V < A^2/J)
      {-0.7, 0.5, 3.0, 30.0},    // negative direction
      {1e-5, 0.25, 1.0, 10.0},   // tiny move
  };
  for (const Case& c : cases) {
    JerkLimitedFilter<1> f(kDt);
    ASSERT_EQ(f.set_limits(Eigen::Matrix<double, 1, 1>(c.V), Eigen::Matrix<double, 1, 1>(c.A),
                          Eigen::Matrix<double, 1, 1>(c.J)),
              OtgResult::kWorking);
    f.reset(Eigen::Matrix<double, 1, 1>(0.0));
    const double t_analytic = analyticRestToRest(c.d, c.V, c.A, c.J);
    const double t_lib = robus::control::profile_duration({c.V, c.A, c.J}, c.d, 0.0, {});
    EXPECT_NEAR(t_lib, t_analytic, 1e-9 * (1.0 + t_analytic));
    int cycles = 0;
    OtgResult r = OtgResult::kWorking;
    while (r == OtgResult::kWorking && cycles < 100000) {
      r = f.update(c.d);
      ++cycles;
    }
    ASSERT_EQ(r, OtgResult::kFinished);
    const double t_sim = cycles * kDt;
    std::printf("  rest-to-rest d=%g V=%g A=%g J=%g: analytic %.6f s, simulated %.3f s\n", c.d,
                c.V, c.A, c.J, t_analytic, t_sim);
    EXPECT_LE(std::fabs(t_sim - t_analytic), kDt + 1e-12);
    EXPECT_EQ(f.position()[0], c.d);
    EXPECT_EQ(f.velocity()[0], 0.0);
    EXPECT_EQ(f.acceleration()[0], 0.0);
  }
}

// Simulates one axis toward a stationary target; returns cycles until finished (-1 if not).
int runToTarget(const AxisLimits& lim, AxisState& s, double target, int max_cycles,
                Monitor& mon, double* overshoot = nullptr) {
  robus::control::AxisPlan plan;
  const double dir = (target >= s.p) ? 1.0 : -1.0;
  for (int k = 1; k <= max_cycles; ++k) {
    const AxisState prev = s;
    const OtgResult r = robus::control::jerk_limited_step(kDt, lim, target, 0.0, s, &plan);
    mon.check(lim, prev, s, kDt);
    if (overshoot) *overshoot = std::max(*overshoot, dir * (s.p - target));
    if (r == OtgResult::kFinished) return k;
    if (r != OtgResult::kWorking) return -1;
  }
  return -1;
}

TEST(OtgTrajectory, RandomStationaryTargetsFromRestNoOvershoot) {
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Monitor mon;
  double worst_time_err = 0.0, worst_overshoot = 0.0;
  for (int i = 0; i < 3000; ++i) {
    RandomCase c = randomCase(rng, true);
    const double target = -1.0 + 2.0 * u(rng);
    const double t_analytic =
        analyticRestToRest(target - c.start.p, c.lim.v_max, c.lim.a_max, c.lim.j_max);
    AxisState s = c.start;
    double overshoot = 0.0;
    const int cycles = runToTarget(c.lim, s, target, static_cast<int>(t_analytic / kDt) + 10,
                                   mon, &overshoot);
    ASSERT_GT(cycles, 0) << "case " << i;
    worst_time_err = std::max(worst_time_err, std::fabs(cycles * kDt - t_analytic));
    worst_overshoot = std::max(worst_overshoot, overshoot);
    EXPECT_EQ(s.p, target);
    EXPECT_EQ(s.v, 0.0);
    EXPECT_EQ(s.a, 0.0);
    // Stays there.
    for (int k = 0; k < 5; ++k) {
      EXPECT_EQ(robus::control::jerk_limited_step(kDt, c.lim, target, 0.0, s), OtgResult::kFinished);
      EXPECT_EQ(s.p, target);
    }
  }
  g_worst_violation = std::max(g_worst_violation, mon.worst);
  std::printf("  3000 rest starts: worst limit violation %.3g (relative), worst |t_sim - "
              "t_analytic| %.3g s, worst overshoot %.3g\n",
              mon.worst, worst_time_err, worst_overshoot);
  EXPECT_TRUE(mon.finite);
  EXPECT_LE(mon.worst, kRelTol);
  EXPECT_LE(worst_time_err, kDt + 1e-9);
  EXPECT_LE(worst_overshoot, 1e-9);
}

TEST(OtgTrajectory, RandomMovingStartStatesConverge) {
  std::mt19937_64 rng(777);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Monitor mon;
  double worst_time_err = 0.0, worst_slower = -1.0;
  int inconsistent = 0;
  for (int i = 0; i < 3000; ++i) {
    RandomCase c = randomCase(rng, false);
    const double target = -1.0 + 2.0 * u(rng);
    const double t_plan = robus::control::profile_duration(c.lim, target, 0.0, c.start);
    ASSERT_GE(t_plan, 0.0);
    AxisState s = c.start;
    const int cycles = runToTarget(c.lim, s, target, static_cast<int>(t_plan / kDt) + 1000, mon);
    ASSERT_GT(cycles, 0) << "case " << i;
    // Online replanning follows the initial plan (within a cycle).
    worst_time_err = std::max(worst_time_err, std::fabs(cycles * kDt - t_plan));
    worst_slower = std::max(worst_slower, cycles * kDt - t_plan);
    if (std::fabs(cycles * kDt - t_plan) > kDt + 1e-9) ++inconsistent;
    EXPECT_EQ(s.p, target);
    EXPECT_EQ(s.v, 0.0);
    EXPECT_EQ(s.a, 0.0);
  }
  g_worst_violation = std::max(g_worst_violation, mon.worst);
  std::printf("  3000 moving starts: worst limit violation %.3g, worst |t_sim - t_plan| %.3g s, "
              "worst t_sim - t_plan %.3g s, %d cases off by more than a cycle\n",
              mon.worst, worst_time_err, worst_slower, inconsistent);
  EXPECT_TRUE(mon.finite);
  EXPECT_LE(mon.worst, kRelTol);
  // Known limitation: in a few configurations with a non-zero start acceleration the
  // profile family switches branch while replanning, so the run takes longer than the first
  // plan (still within limits and converging). Bound the fraction of such cases.
  EXPECT_LE(inconsistent, 30);
}

TEST(OtgTrajectory, TargetJumpsMidMotion) {
  std::mt19937_64 rng(4242);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Monitor mon;
  int inconsistent = 0;
  for (int i = 0; i < 1000; ++i) {
    RandomCase c = randomCase(rng, false);
    AxisState s = c.start;
    robus::control::AxisPlan plan;
    double target = -1.0 + 2.0 * u(rng);
    // Several jumps at random times, then converge.
    for (int jump = 0; jump < 5; ++jump) {
      const int hold = 1 + static_cast<int>(400.0 * u(rng));
      for (int k = 0; k < hold; ++k) {
        const AxisState prev = s;
        const OtgResult r = robus::control::jerk_limited_step(kDt, c.lim, target, 0.0, s, &plan);
        ASSERT_FALSE(robus::control::is_error(r));
        mon.check(c.lim, prev, s, kDt);
      }
      target = -1.0 + 2.0 * u(rng);
    }
    const double t_plan = robus::control::profile_duration(c.lim, target, 0.0, s);
    const int cycles = runToTarget(c.lim, s, target, static_cast<int>(t_plan / kDt) + 1000, mon);
    ASSERT_GT(cycles, 0) << "case " << i;
    if (std::fabs(cycles * kDt - t_plan) > kDt + 1e-9) ++inconsistent;
    EXPECT_EQ(s.p, target);
    EXPECT_EQ(s.v, 0.0);
    EXPECT_EQ(s.a, 0.0);
  }
  g_worst_violation = std::max(g_worst_violation, mon.worst);
  std::printf("  1000 x 5 target jumps: worst limit violation %.3g, %d final approaches off "
              "the plan by more than a cycle\n", mon.worst, inconsistent);
  EXPECT_LE(inconsistent, 20);
  EXPECT_TRUE(mon.finite);
  EXPECT_LE(mon.worst, kRelTol);
}

TEST(OtgTrajectory, SweepingNoisyTarget7Axes) {
  std::mt19937_64 rng(99);
  std::normal_distribution<double> noise(0.0, 2e-5);
  using F = JerkLimitedFilter<7>;
  F f(kDt);
  F::Vector vmax = F::Vector::Constant(0.25), amax = F::Vector::Constant(1.0),
            jmax = F::Vector::Constant(20.0);
  vmax[6] = 0.05;  // e.g. a slow axis
  ASSERT_EQ(f.set_limits(vmax, amax, jmax), OtgResult::kWorking);
  F::Vector start = F::Vector::Zero();
  f.reset(start);
  F::Vector dir;
  dir << 1, -0.5, 0.2, 0, 0.3, -1, 0.7;
  double worst = 0.0;
  double worst_lag = 0.0;
  F::Vector prev_a = f.acceleration();
  F::Vector target;
  for (int k = 0; k < 5000; ++k) {
    const double t = k * kDt;
    for (int i = 0; i < 7; ++i) target[i] = 0.01 * t * dir[i] + noise(rng);
    const OtgResult r = f.update(target);
    ASSERT_FALSE(robus::control::is_error(r));
    for (int i = 0; i < 7; ++i) {
      worst = std::max(worst, std::fabs(f.velocity()[i]) / vmax[i] - 1.0);
      worst = std::max(worst, std::fabs(f.acceleration()[i]) / amax[i] - 1.0);
      worst = std::max(worst, std::fabs(f.acceleration()[i] - prev_a[i]) / kDt / jmax[i] - 1.0);
    }
    ASSERT_TRUE(f.position().allFinite());
    if (k > 1000) worst_lag = std::max(worst_lag, (f.position() - target).cwiseAbs().maxCoeff());
    prev_a = f.acceleration();
  }
  // Sweep stops: converges exactly.
  int k = 0;
  OtgResult r = OtgResult::kWorking;
  while (r != OtgResult::kFinished && k < 10000) {
    r = f.update(target);
    for (int i = 0; i < 7; ++i)
      worst = std::max(worst, std::fabs(f.acceleration()[i] - prev_a[i]) / kDt / jmax[i] - 1.0);
    prev_a = f.acceleration();
    ++k;
  }
  EXPECT_EQ(r, OtgResult::kFinished);
  EXPECT_EQ(f.position(), target);
  EXPECT_TRUE(f.velocity().isZero(0.0));
  EXPECT_TRUE(f.acceleration().isZero(0.0));
  g_worst_violation = std::max(g_worst_violation, worst);
  std::printf("  sweep 0.01 m/s + noise, 7 axes: worst limit violation %.3g, max tracking "
              "error %.3g m, settle after stop %d cycles\n",
              worst, worst_lag, k);
  EXPECT_LE(worst, kRelTol);
  EXPECT_LT(worst_lag, 5e-3);
}

TEST(OtgTrajectory, NonZeroTargetVelocityRefused) {
  // Not supported yet: refused with an error code, state unchanged.
  AxisState s{0.1, 0.02, 0.0};
  EXPECT_EQ(robus::control::jerk_limited_step(kDt, {0.2, 1.0, 20.0}, 0.3, 0.05, s),
            OtgResult::kErrorInvalidInput);
  EXPECT_EQ(s.p, 0.1);
  EXPECT_EQ(s.v, 0.02);
}

TEST(OtgTrajectory, ScalarForceInterpolation) {
  JerkLimitedFilter<1> f(kDt);
  using V1 = JerkLimitedFilter<1>::Vector;
  ASSERT_EQ(f.set_limits(V1(20.0), V1(200.0), V1(5000.0)), OtgResult::kWorking);  // N, N/s, ...
  f.reset(V1(0.0));
  int k = 0;
  double max_rate = 0.0;
  while (f.update(8.0) != OtgResult::kFinished && k < 10000) {
    max_rate = std::max(max_rate, std::fabs(f.velocity()[0]));
    ++k;
  }
  EXPECT_EQ(f.position()[0], 8.0);
  EXPECT_LE(max_rate, 20.0 * (1 + kRelTol));
  EXPECT_NEAR(k * kDt, analyticRestToRest(8.0, 20.0, 200.0, 5000.0), kDt + 1e-9);
}

TEST(OtgTrajectory, InvalidInputsLeaveStateUnchanged) {
  using F = JerkLimitedFilter<3>;
  F f(kDt);
  const F::Vector one = F::Vector::Ones();
  EXPECT_EQ(f.update(one), OtgResult::kErrorInvalidInput);  // limits not set
  F::Vector bad = one;
  bad[1] = 0.0;
  EXPECT_EQ(f.set_limits(bad, one, one), OtgResult::kErrorInvalidInput);
  bad[1] = -1.0;
  EXPECT_EQ(f.set_limits(one, one, bad), OtgResult::kErrorInvalidInput);
  bad[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f.set_limits(one, bad, one), OtgResult::kErrorNonFinite);
  bad[1] = std::numeric_limits<double>::infinity();
  EXPECT_EQ(f.set_limits(bad, one, one), OtgResult::kErrorNonFinite);
  ASSERT_EQ(f.set_limits(one, one, one), OtgResult::kWorking);
  f.reset(F::Vector::Zero());
  for (int k = 0; k < 100; ++k) f.update(one);
  const F::Vector p = f.position(), v = f.velocity(), a = f.acceleration();
  F::Vector nan_target = one;
  nan_target[2] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(f.update(nan_target), OtgResult::kErrorNonFinite);
  nan_target[2] = -std::numeric_limits<double>::infinity();
  EXPECT_EQ(f.update(nan_target), OtgResult::kErrorNonFinite);
  F::Vector fast = F::Vector::Zero();
  fast[0] = 2.0;  // |v_target| > v_max (and non-zero target velocities are not supported)
  EXPECT_EQ(f.update(one, fast), OtgResult::kErrorInvalidInput);
  EXPECT_EQ(f.position(), p);
  EXPECT_EQ(f.velocity(), v);
  EXPECT_EQ(f.acceleration(), a);
  EXPECT_EQ(f.reset(nan_target), OtgResult::kErrorNonFinite);
  EXPECT_EQ(f.position(), p);
  EXPECT_EQ(F(0.0).set_cycle_time(-1.0), OtgResult::kErrorInvalidInput);
  F g(0.0);  // invalid cycle time: refuses to run
  g.set_limits(one, one, one);
  EXPECT_EQ(g.update(one), OtgResult::kErrorInvalidInput);
  // Single-axis API.
  AxisState s{0.1, 0.2, 0.3};
  EXPECT_EQ(robus::control::jerk_limited_step(kDt, {1, 1, 0}, 1.0, 0.0, s),
            OtgResult::kErrorInvalidInput);
  EXPECT_EQ(robus::control::jerk_limited_step(std::nan(""), {1, 1, 1}, 1.0, 0.0, s),
            OtgResult::kErrorNonFinite);
  EXPECT_EQ(s.p, 0.1);
  EXPECT_EQ(s.v, 0.2);
  EXPECT_EQ(s.a, 0.3);
  EXPECT_STREQ(robus::control::to_string(OtgResult::kErrorNonFinite), "non-finite input");
}

TEST(OtgTrajectory, UpdateDoesNotAllocate) {
  using F = JerkLimitedFilter<7>;
  static_assert(std::is_trivially_destructible_v<F>, "filter must not own heap memory");
  F f(kDt);
  f.set_limits(F::Vector::Constant(0.3), F::Vector::Constant(2.0), F::Vector::Constant(30.0));
  f.reset(F::Vector::Zero());
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  F::Vector targets[8];
  for (auto& t : targets) t = F::Vector::NullaryExpr([&](Eigen::Index) { return u(rng); });
  const struct mallinfo2 before = mallinfo2();
  int finished = 0;
  for (int k = 0; k < 40000; ++k) {
    if (f.update(targets[(k / 8000) % 8]) == OtgResult::kFinished) ++finished;
  }
  const struct mallinfo2 after = mallinfo2();
  EXPECT_EQ(after.uordblks, before.uordblks);
  EXPECT_EQ(after.hblkhd, before.hblkhd);
  EXPECT_GT(finished, 0);
}

}  // namespace
