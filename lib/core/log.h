#pragma once
// Logging to stderr with levels. stdout is reserved for results (JSON, CSV).
#include <sstream>
#include <string>

namespace robus::log {

enum class Level : int { kError = 0, kWarn = 1, kInfo = 2, kDebug = 3 };

void set_level(Level level);
Level level();
// Prefix of every line, normally the tool name.
void set_prefix(const std::string& prefix);
void write(Level level, const std::string& message);

namespace detail {
template <typename... Args>
std::string concat(const Args&... args) {
  std::ostringstream os;
  (os << ... << args);
  return os.str();
}
}  // namespace detail

template <typename... Args>
void error(const Args&... args) { write(Level::kError, detail::concat(args...)); }
template <typename... Args>
void warn(const Args&... args) {
  if (level() >= Level::kWarn) write(Level::kWarn, detail::concat(args...));
}
template <typename... Args>
void info(const Args&... args) {
  if (level() >= Level::kInfo) write(Level::kInfo, detail::concat(args...));
}
template <typename... Args>
void debug(const Args&... args) {
  if (level() >= Level::kDebug) write(Level::kDebug, detail::concat(args...));
}

}  // namespace robus::log
