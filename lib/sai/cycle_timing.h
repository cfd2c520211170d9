#pragma once
// Timing of a fixed-rate loop, gathered without allocation: the period between successive
// cycles and the latency of each cycle's round trip, in a histogram of 10 us bins up to 20 ms
// (plus one overflow bin), and the deadlines missed. The summary reports median, p99 and max.
#include <array>
#include <cstdint>

#include <nlohmann/json.hpp>

namespace robus::sai {

class DurationHistogram {
 public:
  static constexpr double kBinS = 10e-6;
  static constexpr int kBins = 2000;  // 0 .. 20 ms, then overflow
  void add(double seconds);
  std::uint64_t count() const { return count_; }
  double quantile(double q) const;  // upper edge of the bin holding the quantile (s)
  double max() const { return max_; }
  // {"count", "median_ms", "p99_ms", "p999_ms", "max_ms", "bins_ms": [[upper edge, count]...]}
  // (only the non-empty bins).
  nlohmann::json to_json() const;

 private:
  std::array<std::uint64_t, kBins + 1> bins_{};
  std::uint64_t count_ = 0;
  double max_ = 0.0;
};

struct CycleTiming {
  DurationHistogram period;      // start of one cycle to the start of the next
  DurationHistogram round_trip;  // the cycle's Redis round trip
  std::uint64_t cycles = 0;
  std::uint64_t missed = 0;      // round trip done after its deadline
  std::uint64_t skipped = 0;     // ticks skipped after an overrun
  int missed_in_row = 0, worst_missed_in_row = 0;
  nlohmann::json to_json(double deadline_s) const;
};

}  // namespace robus::sai
