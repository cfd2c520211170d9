// ns per update of the jerk-limited online trajectory generator for 6 and 7 axes.
#include <benchmark/benchmark.h>

#include <random>

#include "control/trajectory_generator.h"

namespace {

using robus::control::JerkLimitedFilter;
using robus::control::OtgResult;

// Point-to-point: a new random target every 1500 cycles (mostly mid-motion replanning).
template <int N>
void BM_OtgPointToPoint(benchmark::State& state) {
  using F = JerkLimitedFilter<N>;
  F f(1e-3);
  f.set_limits(F::Vector::Constant(0.3), F::Vector::Constant(2.0), F::Vector::Constant(30.0));
  f.reset(F::Vector::Zero());
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  typename F::Vector targets[16];
  for (auto& t : targets) t = F::Vector::NullaryExpr([&](Eigen::Index) { return u(rng); });
  long k = 0;
  long finished = 0;
  for (auto _ : state) {
    const OtgResult r = f.update(targets[(k / 1500) % 16]);
    finished += (r == OtgResult::kFinished);
    benchmark::DoNotOptimize(f.position().data());
    ++k;
  }
  state.counters["finished_frac"] = static_cast<double>(finished) / static_cast<double>(k);
}

// Target jumps every 37 cycles (cold replanning, no warm start hit).
template <int N>
void BM_OtgJumpingTarget(benchmark::State& state) {
  using F = JerkLimitedFilter<N>;
  F f(1e-3);
  f.set_limits(F::Vector::Constant(0.3), F::Vector::Constant(2.0), F::Vector::Constant(30.0));
  f.reset(F::Vector::Zero());
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  typename F::Vector targets[64];
  for (auto& t : targets) t = F::Vector::NullaryExpr([&](Eigen::Index) { return u(rng); });
  long k = 0;
  for (auto _ : state) {
    f.update(targets[(k / 37) % 64]);
    benchmark::DoNotOptimize(f.position().data());
    ++k;
  }
}

// Target moving every cycle (sweep at 0.01 m/s with noise).
template <int N>
void BM_OtgSweep(benchmark::State& state) {
  using F = JerkLimitedFilter<N>;
  F f(1e-3);
  f.set_limits(F::Vector::Constant(0.3), F::Vector::Constant(2.0), F::Vector::Constant(30.0));
  f.reset(F::Vector::Zero());
  std::mt19937_64 rng(3);
  std::normal_distribution<double> noise(0.0, 2e-5);
  typename F::Vector noise_table[256];
  for (auto& t : noise_table)
    t = F::Vector::NullaryExpr([&](Eigen::Index) { return noise(rng); });
  long k = 0;
  typename F::Vector target;
  for (auto _ : state) {
    const double s = 0.01 * 1e-3 * static_cast<double>(k % 100000);
    target = F::Vector::Constant(s) + noise_table[k % 256];
    f.update(target);
    benchmark::DoNotOptimize(f.position().data());
    ++k;
  }
}

BENCHMARK_TEMPLATE(BM_OtgPointToPoint, 6);
BENCHMARK_TEMPLATE(BM_OtgPointToPoint, 7);
BENCHMARK_TEMPLATE(BM_OtgJumpingTarget, 6);
BENCHMARK_TEMPLATE(BM_OtgJumpingTarget, 7);
BENCHMARK_TEMPLATE(BM_OtgSweep, 6);
BENCHMARK_TEMPLATE(BM_OtgSweep, 7);

}  // namespace

BENCHMARK_MAIN();
