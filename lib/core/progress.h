#pragma once
// A progress bar on stderr. It draws only when stderr is a terminal and the tool is not
// --quiet, so pipelines and CI logs stay clean. Thread-safe: workers may call advance().
#include <atomic>
#include <chrono>
#include <cstddef>
#include <mutex>
#include <string>

namespace robus {

class ProgressBar {
 public:
  ProgressBar(std::string label, std::size_t total);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void advance(std::size_t n = 1);
  void set(std::size_t done);
  // Extra text after the bar (e.g. "leg 3/20, 14.8 N").
  void set_status(const std::string& status);
  void finish();

  // Global switch, set by the command layer from --quiet and isatty(stderr).
  static void set_enabled(bool enabled);
  static bool enabled();

 private:
  void draw(bool force);

  std::string label_;
  std::size_t total_;
  std::atomic<std::size_t> done_{0};
  std::string status_;
  std::mutex mutex_;
  std::chrono::steady_clock::time_point start_, last_draw_;
  bool active_;
  bool finished_ = false;
};

}  // namespace robus
