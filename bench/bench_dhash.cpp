// dHash and HammingIndex throughput (Google Benchmark). items_per_second is frames/s
// (hashes/s) or queries/s. Fixtures: the 40 ultrasound frames (820 x 616 grey PNG) of
// tests/data/dhash. scripts/bench-dhash.sh runs this next to the Pillow reference.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "image/dhash.h"
#include "image/hamming_index.h"

namespace ri = robus::image;

namespace {

const std::vector<std::string>& fixture_paths() {
  static const std::vector<std::string> paths = [] {
    std::vector<std::string> out;
    const std::filesystem::path dir = std::filesystem::path(ROBUS_SOURCE_DIR) / "tests/data/dhash";
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      const std::string name = e.path().filename().string();
      if (name.rfind("NwirePhantomFreehand_", 0) == 0 && e.path().extension() == ".png") {
        out.push_back(e.path().string());
      }
    }
    std::sort(out.begin(), out.end());
    return out;
  }();
  return paths;
}

const std::vector<cv::Mat>& decoded_frames() {
  static const std::vector<cv::Mat> frames = [] {
    std::vector<cv::Mat> out;
    for (const auto& p : fixture_paths()) out.push_back(ri::load_gray(p));
    return out;
  }();
  return frames;
}

// Hashes of decoded 820 x 616 frames in memory, one thread, with a given kernel.
void BM_DhashInMemory(benchmark::State& state, const char* isa) {
  if (!ri::detail::set_dhash_isa(isa)) {
    state.SkipWithError("kernel not supported on this CPU");
    return;
  }
  const auto& frames = decoded_frames();
  ri::DHasher hasher;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(hasher.hash(frames[i]));
    if (++i == frames.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
  state.SetLabel(std::string(ri::detail::dhash_isa()) + " " +
                 std::to_string(frames[0].cols) + "x" + std::to_string(frames[0].rows));
  ri::detail::set_dhash_isa("");
}
BENCHMARK_CAPTURE(BM_DhashInMemory, best, "");
BENCHMARK_CAPTURE(BM_DhashInMemory, avx512, "avx512");
BENCHMARK_CAPTURE(BM_DhashInMemory, avx2, "avx2");
BENCHMARK_CAPTURE(BM_DhashInMemory, sse2, "sse2");

// PNG decoding alone: cv::imread(path, IMREAD_UNCHANGED), one thread.
void BM_PngDecodeOnly(benchmark::State& state) {
  const auto& paths = fixture_paths();
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(cv::imread(paths[i], cv::IMREAD_UNCHANGED).data);
    if (++i == paths.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PngDecodeOnly)->Unit(benchmark::kMicrosecond);

// End to end on one thread: load_gray (read + decode + grey) + hash.
void BM_EndToEndOneThread(benchmark::State& state) {
  const auto& paths = fixture_paths();
  ri::DHasher hasher;
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(hasher.hash(ri::load_gray(paths[i])));
    if (++i == paths.size()) i = 0;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_EndToEndOneThread)->Unit(benchmark::kMicrosecond);

// End to end through hash_files over the 40 files; arg = threads (0 = all cores).
void BM_HashFiles(benchmark::State& state) {
  const auto& paths = fixture_paths();
  const int threads = static_cast<int>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(ri::hash_files(paths, threads).data());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(paths.size()));
  state.SetLabel("threads=" + std::to_string(threads ? threads
                                                     : static_cast<int>(std::thread::hardware_concurrency())));
}
BENCHMARK(BM_HashFiles)->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime();

// HammingIndex: 10^5 database hashes x 10^5 queries, all of them per iteration.
// arg0 = 0: random queries (nearest distance ~17, the hard case);
//        1: near duplicates (0..7 bits flipped from a database entry, the dedup case);
// arg1 = threads (0 = all cores).
void BM_HammingIndex(benchmark::State& state) {
  constexpr std::size_t kN = 100000;
  std::mt19937_64 rng(7);
  std::vector<ri::Hash64> db(kN), queries(kN);
  for (auto& h : db) h = rng();
  for (auto& q : queries) {
    if (state.range(0) == 0) {
      q = rng();
    } else {
      q = db[rng() % kN];
      for (int k = 0, f = static_cast<int>(rng() % 8); k < f; ++k) q ^= 1ULL << (rng() % 64);
    }
  }
  const ri::HammingIndex index(db);
  const int threads = static_cast<int>(state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(index.nearest_all(queries, threads).data());
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(kN));
  state.SetLabel(std::string(state.range(0) ? "near-duplicate" : "random") +
                 " queries, 1e5 x 1e5, threads=" + std::to_string(threads));
}
BENCHMARK(BM_HammingIndex)
    ->Args({0, 1})
    ->Args({0, 0})
    ->Args({1, 1})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(2);

// The same linear scan without the index, for comparison (1e4 queries x 1e5).
void BM_HammingBruteForce(benchmark::State& state) {
  constexpr std::size_t kN = 100000;
  std::mt19937_64 rng(7);
  std::vector<ri::Hash64> db(kN), queries(10000);
  for (auto& h : db) h = rng();
  for (auto& q : queries) q = rng();
  const ri::HammingIndex index(db);
  for (auto _ : state) {
    for (auto q : queries) benchmark::DoNotOptimize(index.nearest_brute_force(q));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(queries.size()));
}
BENCHMARK(BM_HammingBruteForce)->Unit(benchmark::kMillisecond)->Iterations(2);

}  // namespace

BENCHMARK_MAIN();
