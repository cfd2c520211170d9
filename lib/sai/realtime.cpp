#include "sai/realtime.h"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <cerrno>

#include <cstring>

namespace robus::sai {

std::string use_realtime_priority(int priority) {
  if (priority <= 0) return "";
  // Pages locked in memory: a page fault on memory the kernel reclaimed (or a huge page it
  // split) costs milliseconds, the size of a cycle.
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) return std::string("mlockall: ") + std::strerror(errno);
  sched_param p{};
  p.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
  return rc == 0 ? "" : std::string(std::strerror(rc));
}

}  // namespace robus::sai
