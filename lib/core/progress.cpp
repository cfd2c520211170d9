#include "core/progress.h"

#include <unistd.h>

#include <cstdio>

namespace robus {
namespace {
bool g_enabled = ::isatty(STDERR_FILENO) != 0;
}

void ProgressBar::set_enabled(bool enabled) { g_enabled = enabled; }
bool ProgressBar::enabled() { return g_enabled; }

ProgressBar::ProgressBar(std::string label, std::size_t total)
    : label_(std::move(label)), total_(total), start_(std::chrono::steady_clock::now()),
      last_draw_(start_ - std::chrono::seconds(1)), active_(g_enabled) {
  draw(true);
}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::advance(std::size_t n) {
  done_ += n;
  draw(false);
}

void ProgressBar::set(std::size_t done) {
  done_ = done;
  draw(false);
}

void ProgressBar::set_status(const std::string& status) {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    status_ = status;
  }
  draw(false);
}

void ProgressBar::finish() {
  if (finished_) return;
  done_ = total_;
  draw(true);
  if (active_) std::fputc('\n', stderr);
  finished_ = true;
}

void ProgressBar::draw(bool force) {
  if (!active_) return;
  std::unique_lock<std::mutex> lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock()) return;
  const auto now = std::chrono::steady_clock::now();
  if (!force && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  const std::size_t done = done_;
  const double frac = total_ ? static_cast<double>(done) / static_cast<double>(total_) : 1.0;
  constexpr int kWidth = 30;
  const int filled = static_cast<int>(frac * kWidth + 0.5);
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.append(static_cast<std::size_t>(kWidth - filled), '.');
  std::fprintf(stderr, "\r%s [%s] %5.1f%% %zu/%zu %.1fs %s\x1b[K", label_.c_str(), bar.c_str(),
               100.0 * frac, done, total_, elapsed, status_.c_str());
  std::fflush(stderr);
}

}  // namespace robus
