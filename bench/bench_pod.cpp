// pod-extract's streaming estimator: samples per second (the replay controller calls it at
// 1 kHz, so one update must cost far less than a millisecond), against the batch SVD of the
// snapshot matrix that a direct implementation of the paper's equation would compute.
#include <benchmark/benchmark.h>

#include <random>
#include <vector>

#include "force/contact_direction.h"

namespace {

std::vector<Eigen::Vector3d> forces(std::size_t n) {
  std::mt19937_64 rng(1);
  std::normal_distribution<double> g(0.0, 0.1);
  std::vector<Eigen::Vector3d> f(n);
  for (std::size_t i = 0; i < n; ++i) f[i] = Eigen::Vector3d(g(rng), g(rng), -13.0 + g(rng));
  return f;
}

void BM_StreamingPod(benchmark::State& state) {
  const auto f = forces(1 << 16);
  robus::force::ContactDirectionEstimator est({static_cast<int>(state.range(0))});
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(est.update(f[i]).n);
    i = (i + 1) & ((1 << 16) - 1);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["samples_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_StreamingPod)->Arg(100)->Arg(1000);

void BM_BatchSvdPod(benchmark::State& state) {
  const int window = static_cast<int>(state.range(0));
  const auto f = forces(1 << 16);
  Eigen::Matrix3Xd S(3, window);
  std::size_t i = 0;
  for (auto _ : state) {
    for (int c = 0; c < window; ++c) S.col(c) = f[(i + static_cast<std::size_t>(c)) & ((1 << 16) - 1)];
    benchmark::DoNotOptimize(robus::force::snapshot_pod(S).n);
    i = (i + 1) & ((1 << 16) - 1);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["samples_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BatchSvdPod)->Arg(100);

}  // namespace

BENCHMARK_MAIN();
