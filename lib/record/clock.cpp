#include "record/clock.h"

#include <time.h>

namespace robus::record {

double realtime_now() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

HostClock::HostClock() {
  // Take the two clocks back to back; the pairing error is well under a microsecond.
  zero_ = std::chrono::steady_clock::now();
  realtime_at_zero_ = realtime_now();
}

double HostClock::now() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - zero_).count();
}

}  // namespace robus::record
