// B-mode simulator throughput: 256 x 256 images per second on one core (the requirement is at
// least 200/s), over representative probe poses: soft tissue below the costal margin, over the
// ribs (shadowed), sagittal through the gallbladder, and a half-lifted (partial contact) pose.
#include <benchmark/benchmark.h>

#include <Eigen/Geometry>
#include <vector>

#include "sim/bmode.h"
#include "sim/phantom.h"

namespace {

using robus::sim::BModeSimulator;
using robus::sim::Phantom;

Eigen::Isometry3d skin_pose(const Phantom& ph, double x, double z, const Eigen::Vector3d& lateral, double press) {
  const Eigen::Vector3d n = ph.skin_normal(x, z);
  const Eigen::Vector3d t = (lateral - lateral.dot(n) * n).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = t;
  T.linear().col(1) = n.cross(t);
  T.linear().col(2) = n;
  T.translation() = ph.skin_point(x, z) - press * n;
  return T;
}

std::vector<Eigen::Isometry3d> poses(const Phantom& ph) {
  const Eigen::Vector3d X(1, 0, 0), Z(0, 0, 1);
  return {skin_pose(ph, 0.03, -0.05, X, 0.006), skin_pose(ph, 0.07, 0.08, X, 0.006),
          skin_pose(ph, 0.045, 0.0, Z, 0.006),
          skin_pose(ph, -0.05, -0.02, X, 0.003) * Eigen::AngleAxisd(-0.35, Eigen::Vector3d::UnitY())};
}

void BM_BModeRender(benchmark::State& state) {
  const Phantom ph;
  BModeSimulator sim(ph);
  const auto ps = poses(ph);
  const std::size_t which = static_cast<std::size_t>(state.range(0));
  cv::Mat img;
  std::uint64_t frame = 0;
  for (auto _ : state) {
    // range(0) < poses: that pose; otherwise cycle through all of them.
    const auto& pose = which < ps.size() ? ps[which] : ps[frame % ps.size()];
    sim.render(pose, frame++, img);
    benchmark::DoNotOptimize(img.data);
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["images_per_s"] = benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_BModeRender)->ArgName("pose")->Arg(0)->Arg(1)->Arg(2)->Arg(3)->Arg(4)->Unit(benchmark::kMillisecond);

}  // namespace
BENCHMARK_MAIN();
