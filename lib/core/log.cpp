#include "core/log.h"

#include <cstdio>
#include <mutex>

namespace robus::log {
namespace {
Level g_level = Level::kInfo;
std::string g_prefix = "robus";
std::mutex g_mutex;
}  // namespace

void set_level(Level level) { g_level = level; }
Level level() { return g_level; }
void set_prefix(const std::string& prefix) { g_prefix = prefix; }

void write(Level level, const std::string& message) {
  static const char* const kNames[] = {"error", "warning", "info", "debug"};
  std::lock_guard<std::mutex> lock(g_mutex);
  std::fprintf(stderr, "%s: %s%s%s\n", g_prefix.c_str(),
               level == Level::kInfo ? "" : kNames[static_cast<int>(level)],
               level == Level::kInfo ? "" : ": ", message.c_str());
  std::fflush(stderr);
}

}  // namespace robus::log
