#include "image/hamming_index.h"

#include <algorithm>
#include <limits>
#include <stdexcept>

#include "core/parallel_for.h"

#if defined(__x86_64__) || defined(__i386__)
#define ROBUS_HI_X86 1
#include <immintrin.h>
#endif

namespace robus::image {

namespace {

// All 16-bit masks ordered by popcount; masks with popcount r are
// kMasks.mask[kMasks.first[r] .. kMasks.first[r + 1]).
struct MaskTable {
  std::uint16_t mask[1 << 16];
  int first[18];
  MaskTable() {
    int at = 0;
    for (int r = 0; r <= 16; ++r) {
      first[r] = at;
      for (int m = 0; m < (1 << 16); ++m) {
        if (__builtin_popcount(static_cast<unsigned>(m)) == r) mask[at++] = static_cast<std::uint16_t>(m);
      }
    }
    first[17] = at;
  }
};

const MaskTable& masks() {
  static const MaskTable table;
  return table;
}

inline std::uint16_t substring(Hash64 h, int t) {
  return static_cast<std::uint16_t>(h >> (16 * t));
}

struct Best {
  int distance = 65;
  std::size_t index = std::numeric_limits<std::size_t>::max();
  inline void offer(int d, std::size_t i) {
    if (d < distance || (d == distance && i < index)) {
      distance = d;
      index = i;
    }
  }
};

double binomial16(int r) {
  static const double c[17] = {1,     16,    120,   560,   1820, 4368, 8008, 11440, 12870,
                               11440, 8008,  4368,  1820,  560,  120,  16,   1};
  return c[r];
}

#if ROBUS_HI_X86
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
// GCC 12's avx512fintrin.h trips the warnings above on its own _mm512_undefined_*.
// Smallest popcount(h[i] ^ q) over n hashes, 8 at a time.
__attribute__((target("popcnt,avx2,avx512f,avx512vpopcntdq"))) int block_min_vpopcnt(
    const Hash64* h, std::size_t n, Hash64 q) {
  const __m512i qv = _mm512_set1_epi64(static_cast<long long>(q));
  __m512i mv = _mm512_set1_epi64(65);
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const __m512i x = _mm512_xor_si512(_mm512_loadu_si512(h + i), qv);
    mv = _mm512_min_epu64(mv, _mm512_popcnt_epi64(x));
  }
  int m = static_cast<int>(_mm512_reduce_min_epu64(mv));
  for (; i < n; ++i) m = std::min(m, __builtin_popcountll(h[i] ^ q));
  return m;
}
#pragma GCC diagnostic pop
#else
int block_min_vpopcnt(const Hash64* h, std::size_t n, Hash64 q) {
  int m = 65;
  for (std::size_t i = 0; i < n; ++i) m = std::min(m, __builtin_popcountll(h[i] ^ q));
  return m;
}
#endif

}  // namespace

// The search, written once and compiled for several instruction sets (the always-inline
// body takes the ISA of the function it is inlined into).
struct HammingIndexImpl {
  using Match = HammingIndex::Match;

  template <bool kVpopcnt>
  __attribute__((always_inline)) static inline Match linear(const HammingIndex& ix, Hash64 q) {
    const Hash64* h = ix.hashes_.data();
    const std::size_t n = ix.hashes_.size();
    Best best;
    constexpr std::size_t kBlock = 256;
    for (std::size_t b = 0; b < n; b += kBlock) {
      const std::size_t e = std::min(n, b + kBlock);
      int block_min = 65;
      if constexpr (kVpopcnt) {
        block_min = block_min_vpopcnt(h + b, e - b, q);
      } else {
        for (std::size_t i = b; i < e; ++i) block_min = std::min(block_min, __builtin_popcountll(h[i] ^ q));
      }
      if (block_min < best.distance) {
        std::size_t i = b;
        while (__builtin_popcountll(h[i] ^ q) != block_min) ++i;
        best.distance = block_min;
        best.index = i;
      }
    }
    return Match{best.index, best.distance};
  }

  template <bool kVpopcnt>
  __attribute__((always_inline)) static inline Match search(const HammingIndex& ix, Hash64 q,
                                                            double linear_cost) {
    const MaskTable& mt = masks();
    const std::size_t n = ix.hashes_.size();
    const double per_bucket = 1.0 + static_cast<double>(n) / HammingIndex::kBuckets;
    const double scan_cost = linear_cost * static_cast<double>(n);
    Best best;
    if (linear_cost <= 0) return linear<kVpopcnt>(ix, q);
    for (int r = 0; r <= 16; ++r) {
      if (best.distance < HammingIndex::kTables * r) break;  // the bound below at t = 0
      // Probing all tables at radius r costs about this many bucket visits.
      if (r > 0 && HammingIndex::kTables * binomial16(r) * per_bucket > scan_cost) {
        return linear<kVpopcnt>(ix, q);
      }
      for (int t = 0; t < HammingIndex::kTables; ++t) {
        // Unseen hashes differ from q by > r - 1 bits in tables >= t and by > r bits in
        // tables < t, so their distance is at least this:
        const int bound = t * (r + 1) + (HammingIndex::kTables - t) * r;
        if (best.distance < bound) return Match{best.index, best.distance};
        const std::uint16_t s = substring(q, t);
        const std::uint32_t* start = ix.start_[t].data();
        const Hash64* keys = ix.keys_[t].data();
        const std::uint32_t* ids = ix.ids_[t].data();
        for (int m = mt.first[r]; m < mt.first[r + 1]; ++m) {
          const std::uint16_t bucket = s ^ mt.mask[m];
          for (std::uint32_t e = start[bucket], end = start[bucket + 1]; e < end; ++e) {
            best.offer(__builtin_popcountll(keys[e] ^ q), ids[e]);
          }
        }
      }
    }
    return Match{best.index, best.distance};
  }
};

namespace {

// brute = true: linear scan only (the reference for tests and benchmarks).
using SearchFn = HammingIndex::Match (*)(const HammingIndex&, Hash64, bool brute);

// Linear-scan cost per database entry, in bucket probes (measured on an AMD EPYC with
// 10^5 random hashes: the AVX-512 scan takes ~12 us for 10^5 hashes).
HammingIndex::Match search_default(const HammingIndex& ix, Hash64 q, bool brute) {
  return HammingIndexImpl::search<false>(ix, q, brute ? 0.0 : 0.25);
}
#if ROBUS_HI_X86
__attribute__((target("popcnt"))) HammingIndex::Match search_popcnt(const HammingIndex& ix,
                                                                    Hash64 q, bool brute) {
  return HammingIndexImpl::search<false>(ix, q, brute ? 0.0 : 0.05);
}
// Hardware popcnt for the bucket probes, VPOPCNTQ for the linear scan.
__attribute__((target("popcnt"))) HammingIndex::Match search_avx512(const HammingIndex& ix,
                                                                    Hash64 q, bool brute) {
  return HammingIndexImpl::search<true>(ix, q, brute ? 0.0 : 0.01);
}
#endif

SearchFn pick_search() {
#if ROBUS_HI_X86
  __builtin_cpu_init();
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vpopcntdq")) {
    return search_avx512;
  }
  if (__builtin_cpu_supports("popcnt")) return search_popcnt;
#endif
  return search_default;
}

SearchFn search_fn() {
  static const SearchFn fn = pick_search();
  return fn;
}

}  // namespace

HammingIndex::HammingIndex(std::vector<Hash64> hashes) : hashes_(std::move(hashes)) {
  if (hashes_.size() > std::numeric_limits<std::uint32_t>::max()) {
    throw std::length_error("HammingIndex: too many hashes");
  }
  const std::size_t n = hashes_.size();
  for (int t = 0; t < kTables; ++t) {
    std::vector<std::uint32_t>& start = start_[t];
    start.assign(kBuckets + 1, 0);
    for (Hash64 h : hashes_) ++start[substring(h, t) + 1];
    for (int b = 0; b < kBuckets; ++b) start[b + 1] += start[b];
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    keys_[t].resize(n);
    ids_[t].resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::uint32_t at = fill[substring(hashes_[i], t)]++;
      keys_[t][at] = hashes_[i];
      ids_[t][at] = static_cast<std::uint32_t>(i);
    }
  }
  (void)masks();
  (void)search_fn();
}

HammingIndex::Match HammingIndex::nearest(Hash64 query) const {
  if (hashes_.empty()) throw std::logic_error("HammingIndex::nearest: the index is empty");
  return search_fn()(*this, query, false);
}

HammingIndex::Match HammingIndex::nearest_brute_force(Hash64 query) const {
  if (hashes_.empty()) throw std::logic_error("HammingIndex::nearest: the index is empty");
  return search_fn()(*this, query, true);
}

std::vector<HammingIndex::Match> HammingIndex::nearest_all(const std::vector<Hash64>& queries,
                                                           int threads) const {
  std::vector<Match> out(queries.size(), Match{0, 0});
  if (queries.empty()) return out;
  if (hashes_.empty()) throw std::logic_error("HammingIndex::nearest_all: the index is empty");
  constexpr std::size_t kChunk = 256;
  const std::size_t chunks = (queries.size() + kChunk - 1) / kChunk;
  const SearchFn fn = search_fn();
  parallel_for(chunks, threads, [&](std::size_t c) {
    const std::size_t e = std::min(queries.size(), (c + 1) * kChunk);
    for (std::size_t i = c * kChunk; i < e; ++i) out[i] = fn(*this, queries[i], false);
  });
  return out;
}

}  // namespace robus::image
