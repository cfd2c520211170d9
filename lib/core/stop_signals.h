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
// a new signal compares the count with the signals it has already answered (record-freehand's
// conversion ignores only the one signal that ended the recording, so a second one, whenever it
// came, stops the conversion).
std::uint64_t stop_signal_count();

}  // namespace robus
