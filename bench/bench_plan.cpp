// plan-sweep end to end: a sagittal serpentine of about 20 legs on a 50k-vertex mesh of the
// phantom's skin — Dijkstra start paths, FlipOut shortening in one network, transducer frames
// and timing. Goal (issue): at most 200 ms on the 2-core machine.
#include <benchmark/benchmark.h>

#include "mesh/surface_query.h"
#include "plan/serpentine.h"
#include "sim/phantom.h"

namespace {

struct Fixture {
  robus::mesh::SurfaceMesh surface;
  std::vector<Eigen::Vector3d> normals;
};

const Fixture& fixture() {
  static const Fixture f = [] {
    robus::sim::Phantom ph;
    const auto m = ph.skin_mesh(249, 199);  // 250 x 200 = 50,000 vertices
    Fixture out;
    out.surface.vertices = m.vertices;
    out.surface.triangles = m.triangles;
    out.normals = m.normals;
    return out;
  }();
  return f;
}

void BM_SagittalSerpentine20Legs(benchmark::State& state) {
  const auto& f = fixture();
  const auto axes = robus::plan::sagittal_axes(0.031);  // 11 lateral + 10 connecting legs
  std::size_t legs = 0;
  for (auto _ : state) {
    const auto l = robus::plan::plan_serpentine(f.surface, axes);
    const robus::mesh::MeshSurface surface(f.surface.vertices, f.surface.triangles, f.normals);
    robus::plan::PathOptions po;
    po.binormal_nominal = axes.u_lat;
    const auto path = robus::plan::build_path(l, surface, po);
    benchmark::DoNotOptimize(path.length_m);
    legs = l.size();
  }
  state.counters["legs"] = static_cast<double>(legs);
  state.counters["vertices"] = static_cast<double>(f.surface.vertices.size());
}
BENCHMARK(BM_SagittalSerpentine20Legs)->Unit(benchmark::kMillisecond)->MinTime(2.0);

}  // namespace

BENCHMARK_MAIN();
