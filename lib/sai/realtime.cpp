#include "sai/realtime.h"

#include <pthread.h>
#include <sched.h>

#include <cstring>

namespace robus::sai {

std::string use_realtime_priority(int priority) {
  if (priority <= 0) return "";
  sched_param p{};
  p.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
  return rc == 0 ? "" : std::string(std::strerror(rc));
}

}  // namespace robus::sai
