#pragma once
// Exact nearest-neighbour search over 64-bit hashes (dHashes) by Hamming distance.
//
// Multi-index hashing (Norouzi et al.): each hash is split into 4 disjoint 16-bit
// substrings and indexed in 4 bucket tables. Any hash within distance d of the query
// matches the query in at least one substring within floor(d / 4) bits, so the search
// probes buckets at growing substring radius r and stops as soon as the best distance
// found is below the bound on everything not yet seen. Near duplicates are found after
// a handful of bucket probes. When the next radius would cost more than scanning the
// whole database (far-away queries, e.g. random hashes), it switches to a linear scan
// (AVX-512 VPOPCNTQ when available, hardware popcnt otherwise). Results are always
// exact: the smallest distance, ties broken by the lowest index.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "image/dhash.h"

namespace robus::image {

class HammingIndex {
 public:
  struct Match {
    std::size_t index;  // position in the database vector
    int distance;       // Hamming distance 0..64
  };

  HammingIndex() = default;
  explicit HammingIndex(std::vector<Hash64> hashes);

  std::size_t size() const noexcept { return hashes_.size(); }
  bool empty() const noexcept { return hashes_.empty(); }
  const std::vector<Hash64>& hashes() const noexcept { return hashes_; }

  // Exact nearest neighbour of query (ties: lowest index). Throws std::logic_error if
  // the index is empty. Thread safe (const).
  Match nearest(Hash64 query) const;

  // nearest() for every query, on `threads` threads (0 = hardware concurrency); results
  // in query order.
  std::vector<Match> nearest_all(const std::vector<Hash64>& queries, int threads = 0) const;

  // Reference implementation (linear scan), for tests and benchmarks.
  Match nearest_brute_force(Hash64 query) const;

 private:
  friend struct HammingIndexImpl;
  static constexpr int kTables = 4;
  static constexpr int kBuckets = 1 << 16;

  std::vector<Hash64> hashes_;
  // Per table: bucket b holds entries [start[b], start[b + 1]) of keys/ids, ids ascending.
  std::vector<std::uint32_t> start_[kTables];
  std::vector<Hash64> keys_[kTables];
  std::vector<std::uint32_t> ids_[kTables];
};

}  // namespace robus::image
