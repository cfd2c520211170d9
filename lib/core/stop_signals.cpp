#include "core/stop_signals.h"

#include <csignal>

namespace robus {
namespace {

std::atomic<bool> g_stop{false};
std::atomic<std::uint64_t> g_signals{0};
extern "C" void on_stop_signal(int) {
  g_stop = true;
  g_signals.fetch_add(1);
}

}  // namespace

const std::atomic<bool>& stop_on_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  return g_stop;
}

std::uint64_t stop_signal_count() { return g_signals.load(); }

}  // namespace robus
