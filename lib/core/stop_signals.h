#pragma once
// SIGINT and SIGTERM set one flag that long-running tools poll (record-freehand, record-peer,
// arm-sim), so that they end their work cleanly (a journal closed, a summary written) instead of
// dying mid-write.
#include <atomic>

namespace robus {

// Installs the handlers (once) and returns the flag they set.
const std::atomic<bool>& stop_on_signals();

}  // namespace robus
