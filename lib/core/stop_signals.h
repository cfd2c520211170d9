#pragma once
// SIGINT and SIGTERM set one flag that long-running tools poll (record-freehand, record-peer,
// arm-sim), so that they end their work cleanly (a journal closed, a summary written) instead of
// dying mid-write.
#include <atomic>
#include <cstdint>

namespace robus {

// Installs the handlers (once) and returns the flag they set.
const std::atomic<bool>& stop_on_signals();

// How many SIGINT/SIGTERM arrived since the handlers were installed: a phase that must react to
// a new signal (record-freehand's conversion, after the signal that ended the recording) compares
// the count with the one at its start.
std::uint64_t stop_signal_count();

}  // namespace robus
