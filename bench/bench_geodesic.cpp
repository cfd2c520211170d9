// FlipOut geodesic sweep planning (Google Benchmark). Fixture: a 224 x 224 vertex (50,176
// vertices, 99,458 triangles) height field over 0.30 m (lateral, x) x 0.35 m (longitudinal, y),
// a dome with a saddle-like ripple; quads split along random diagonals. The sweep is a sagittal
// serpentine like Algorithm 1 of the paper: bands of width w along the longitudinal axis, in
// each band the vertices with min and max lateral coordinate (closest to the band centre on
// ties), lateral legs between them alternating direction, plus connecting legs between bands:
// 20 legs in total.
//
//   BM_DijkstraStartPaths  the 20 A* edge paths (network built outside the timing)
//   BM_NetworkBuild        halfedge + intrinsic triangulation build for the 50k mesh
//   BM_Shorten             FlipOut on the shared network with the 20 legs + tracing them in 3D
//   BM_EndToEnd            build + 20 start paths + shorten + 20 traced polylines
#include <benchmark/benchmark.h>

#include <cmath>
#include <limits>
#include <random>
#include <utility>
#include <vector>

#include "mesh/geodesic.h"

namespace rm = robus::mesh;

namespace {

constexpr int kGrid = 224;
constexpr int kLegs = 20;

const rm::SurfaceMesh& fixture() {
  static const rm::SurfaceMesh mesh = [] {
    rm::SurfaceMesh m;
    const int n = kGrid;
    for (int j = 0; j < n; ++j) {
      for (int i = 0; i < n; ++i) {
        const double x = 0.30 * (double(i) / (n - 1) - 0.5);
        const double y = 0.35 * (double(j) / (n - 1) - 0.5);
        const double z = 0.08 * (1.0 - x * x / 0.0225 * 0.7 - y * y / 0.030625 * 0.3) +
                         0.01 * std::sin(18.0 * x) * std::cos(14.0 * y) + 0.02 * x * y / 0.01;
        m.vertices.emplace_back(x, y, z);
      }
    }
    std::mt19937 rng(2024);
    std::bernoulli_distribution coin(0.5);
    for (int j = 0; j + 1 < n; ++j) {
      for (int i = 0; i + 1 < n; ++i) {
        const int a = j * n + i, b = a + 1, c = a + n + 1, d = a + n;
        if (coin(rng)) {
          m.triangles.emplace_back(a, b, c);
          m.triangles.emplace_back(a, c, d);
        } else {
          m.triangles.emplace_back(a, b, d);
          m.triangles.emplace_back(b, c, d);
        }
      }
    }
    return m;
  }();
  return mesh;
}

// Algorithm 1 style serpentine: bands along y, extreme-x vertices per band.
const std::vector<std::pair<int, int>>& legs() {
  static const std::vector<std::pair<int, int>> out = [] {
    const rm::SurfaceMesh& m = fixture();
    const int bands = kLegs / 2 + 1;
    double ymin = std::numeric_limits<double>::max(), ymax = -ymin;
    for (const auto& v : m.vertices) {
      ymin = std::min(ymin, v.y());
      ymax = std::max(ymax, v.y());
    }
    const double w = (ymax - ymin) / bands;
    std::vector<std::pair<int, int>> extremes;  // (min x, max x) per band
    for (int k = 0; k < bands; ++k) {
      const double y0 = ymin + k * w, y1 = y0 + w, yc = 0.5 * (y0 + y1);
      int lo = -1, hi = -1;
      const auto better = [&](int cand, int cur, double sign) {
        if (cur == -1) return true;
        const double dc = sign * (m.vertices[cand].x() - m.vertices[cur].x());
        if (dc != 0.0) return dc > 0.0;
        return std::abs(m.vertices[cand].y() - yc) < std::abs(m.vertices[cur].y() - yc);
      };
      for (int i = 0; i < static_cast<int>(m.vertices.size()); ++i) {
        const double y = m.vertices[i].y();
        if (y < y0 || y >= y1) continue;
        if (better(i, lo, -1.0)) lo = i;
        if (better(i, hi, +1.0)) hi = i;
      }
      extremes.emplace_back(lo, hi);
    }
    std::vector<std::pair<int, int>> path;
    bool forward = true;
    for (int k = 0; static_cast<int>(path.size()) < kLegs; ++k) {
      const int s = forward ? extremes[k].first : extremes[k].second;
      const int e = forward ? extremes[k].second : extremes[k].first;
      path.emplace_back(s, e);
      if (static_cast<int>(path.size()) == kLegs) break;
      path.emplace_back(e, forward ? extremes[k + 1].second : extremes[k + 1].first);
      forward = !forward;
    }
    return path;
  }();
  return out;
}

void BM_DijkstraStartPaths(benchmark::State& state) {
  const rm::SurfaceMesh& m = fixture();
  const auto& L = legs();
  for (auto _ : state) {
    state.PauseTiming();
    rm::GeodesicNetwork net(m);
    state.ResumeTiming();
    for (const auto& [a, b] : L) benchmark::DoNotOptimize(net.add_path(a, b));
  }
  state.counters["legs"] = static_cast<double>(L.size());
}
BENCHMARK(BM_DijkstraStartPaths)->Unit(benchmark::kMillisecond);

void BM_NetworkBuild(benchmark::State& state) {
  const rm::SurfaceMesh& m = fixture();
  for (auto _ : state) {
    rm::GeodesicNetwork net(m);
    benchmark::DoNotOptimize(&net);
  }
  state.counters["vertices"] = static_cast<double>(m.vertices.size());
}
BENCHMARK(BM_NetworkBuild)->Unit(benchmark::kMillisecond);

void BM_Shorten(benchmark::State& state) {
  const rm::SurfaceMesh& m = fixture();
  const auto& L = legs();
  double flips = 0, len = 0, dlen = 0;
  int converged = 0;
  for (auto _ : state) {
    state.PauseTiming();
    rm::GeodesicNetwork net(m);
    for (const auto& [a, b] : L) net.add_path(a, b);
    state.ResumeTiming();
    net.shorten();
    len = dlen = 0;
    converged = 0;
    for (int i = 0; i < net.num_paths(); ++i) {
      const rm::GeodesicPath p = net.path(i);
      len += p.length_m;
      dlen += p.dijkstra_length_m;
      converged += p.converged ? 1 : 0;
    }
    flips = static_cast<double>(net.total_flips());
  }
  state.counters["flips"] = flips;
  state.counters["geodesic_m"] = len;
  state.counters["dijkstra_m"] = dlen;
  state.counters["converged"] = converged;
}
BENCHMARK(BM_Shorten)->Unit(benchmark::kMillisecond);

void BM_EndToEnd(benchmark::State& state) {
  const rm::SurfaceMesh& m = fixture();
  const auto& L = legs();
  size_t points = 0;
  for (auto _ : state) {
    rm::GeodesicNetwork net(m);
    for (const auto& [a, b] : L) net.add_path(a, b);
    net.shorten();
    points = 0;
    for (int i = 0; i < net.num_paths(); ++i) points += net.path(i).points.size();
    benchmark::DoNotOptimize(points);
  }
  state.counters["polyline_points"] = static_cast<double>(points);
}
BENCHMARK(BM_EndToEnd)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
