#pragma once
// What every recording source (F/T, tracker, images) shares: the host clock, the journal, the
// stop flag, and counters the status line and the final report read.
#include <atomic>
#include <cstdint>
#include <string>

#include <nlohmann/json.hpp>

#include "record/clock.h"
#include "record/journal.h"

namespace robus::record {

struct StreamCounters {
  std::atomic<std::uint64_t> samples{0};      // recorded
  std::atomic<std::uint64_t> dropped{0};      // lost on the way (sequence gaps)
  std::atomic<std::uint64_t> garbage{0};      // packets/messages that were not valid
  std::atomic<std::uint64_t> unexpected{0};   // valid messages of a type or name we do not record
  std::atomic<std::uint64_t> reconnects{0};   // times the source came back after a loss
  std::atomic<std::uint64_t> silences{0};     // times the source went quiet
  std::atomic<double> last_value{0.0};        // e.g. |F| in N for the status line

  nlohmann::json to_json() const {
    return {{"samples", samples.load()}, {"dropped", dropped.load()}, {"garbage", garbage.load()},
            {"unexpected", unexpected.load()}, {"reconnects", reconnects.load()}, {"silences", silences.load()}};
  }
};

struct RecordingContext {
  const HostClock& clock;
  JournalWriter& journal;
  const std::atomic<bool>& stop;
  // Logged (warn) and journaled.
  void event(const std::string& source, const std::string& kind, const std::string& message) const;
};

// How long a source may stay silent before it is reported and re-requested.
inline constexpr double kSilenceTimeoutS = 0.5;

}  // namespace robus::record
