// Simulated stereo camera: time to generate the default ~280k-point cloud (640 x 480 rays
// against the phantom, the table, the floor and the clutter, then the noise model), with one
// thread and with all hardware threads; and the cost of writing and reading it as binary PCD.
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <thread>

#include "io/point_cloud.h"
#include "sim/phantom.h"
#include "sim/stereo_camera.h"

namespace {

const robus::sim::Phantom& phantom() {
  static const robus::sim::Phantom p;
  return p;
}

void BM_RenderCloud(benchmark::State& state) {
  robus::sim::StereoCameraOptions o;
  o.threads = static_cast<int>(state.range(0));
  std::size_t points = 0;
  for (auto _ : state) {
    const auto c = robus::sim::render_cloud(phantom(), o);
    points = c.size();
    benchmark::DoNotOptimize(c.points.data());
  }
  state.counters["points"] = static_cast<double>(points);
  state.counters["threads"] = o.threads;
  state.counters["points_per_s"] =
      benchmark::Counter(static_cast<double>(points) * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderCloud)
    ->Arg(1)
    ->Arg(static_cast<int>(std::max(1u, std::thread::hardware_concurrency())))
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

std::string temp_file(const char* name) {
  return (std::filesystem::temp_directory_path() / (std::string("robus_bench_") + std::to_string(::getpid()) + name)).string();
}

void BM_WriteReadPcd(benchmark::State& state) {
  const auto cloud = robus::sim::render_cloud(phantom(), {});
  const bool binary = state.range(0) != 0;
  const std::string path = temp_file(binary ? "_bin.pcd" : "_ascii.pcd");
  for (auto _ : state) {
    robus::io::write_pcd(path, cloud, binary, true);
    const auto r = robus::io::read_point_cloud(path);
    benchmark::DoNotOptimize(r.points.data());
  }
  state.counters["bytes"] = static_cast<double>(std::filesystem::file_size(path));
  std::filesystem::remove(path);
}
BENCHMARK(BM_WriteReadPcd)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
