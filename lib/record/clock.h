#pragma once
// The one host clock every recorded sample is stamped on: CLOCK_MONOTONIC (never steps, not
// slewed backwards by NTP), zero at the start of the recording. The wall-clock time of that
// zero is kept too, so device timestamps given in wall-clock time (OpenIGTLink headers) can be
// compared with the host stamps (latency).
#include <chrono>

namespace robus::record {

class HostClock {
 public:
  HostClock();
  // Seconds since construction on the monotonic clock.
  double now() const;
  // Wall-clock (UNIX epoch) seconds at now() == 0.
  double realtime_at_zero() const { return realtime_at_zero_; }

 private:
  std::chrono::steady_clock::time_point zero_;
  double realtime_at_zero_ = 0.0;
};

// UNIX-epoch seconds now (CLOCK_REALTIME).
double realtime_now();

}  // namespace robus::record
