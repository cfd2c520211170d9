#include "sai/cycle_timing.h"

#include <algorithm>
#include <cmath>

namespace robus::sai {

void DurationHistogram::add(double s) {
  const double v = std::max(0.0, s);
  const int bin = std::min(kBins, static_cast<int>(v / kBinS));
  ++bins_[static_cast<std::size_t>(bin)];
  ++count_;
  max_ = std::max(max_, v);
}

double DurationHistogram::quantile(double q) const {
  if (count_ == 0) return 0.0;
  const auto rank = static_cast<std::uint64_t>(std::ceil(q * static_cast<double>(count_)));
  std::uint64_t seen = 0;
  for (int b = 0; b <= kBins; ++b) {
    seen += bins_[static_cast<std::size_t>(b)];
    if (seen >= std::max<std::uint64_t>(rank, 1)) return b == kBins ? max_ : (b + 1) * kBinS;
  }
  return max_;
}

nlohmann::json DurationHistogram::to_json() const {
  nlohmann::json bins = nlohmann::json::array();
  for (int b = 0; b <= kBins; ++b)
    if (bins_[static_cast<std::size_t>(b)] > 0)
      bins.push_back({b == kBins ? 1e3 * max_ : 1e3 * (b + 1) * kBinS, bins_[static_cast<std::size_t>(b)]});
  return {{"count", count_},
          {"median_ms", 1e3 * quantile(0.5)},
          {"p99_ms", 1e3 * quantile(0.99)},
          {"p999_ms", 1e3 * quantile(0.999)},
          {"max_ms", 1e3 * max_},
          {"bin_ms", 1e3 * kBinS},
          {"bins_ms", bins}};
}

nlohmann::json CycleTiming::to_json(double deadline_s) const {
  return {{"cycles", cycles},
          {"deadline_ms", 1e3 * deadline_s},
          {"missed_deadlines", missed},
          {"missed_share", cycles ? static_cast<double>(missed) / static_cast<double>(cycles) : 0.0},
          {"skipped_ticks", skipped},
          {"worst_missed_in_row", worst_missed_in_row},
          {"period", period.to_json()},
          {"round_trip", round_trip.to_json()}};
}

}  // namespace robus::sai
