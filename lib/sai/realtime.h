#pragma once
// Real-time scheduling for a 1 kHz loop: the process's memory locked (mlockall: no page fault
// in the cycle) and SCHED_FIFO at `priority` for the calling thread only
// (other threads — image reception, rendering, file output — keep the normal scheduler). On a
// loaded machine without it, a compiler or a browser takes the CPU for tens of ms and the loop
// misses its deadlines (docs/arm-sim.md gives the figures). Needs CAP_SYS_NICE (root, or
// `ulimit -r`); the kernel's RT throttling (sched_rt_runtime_us) keeps a runaway loop from
// locking the machine.
#include <string>

namespace robus::sai {

// 0: leave the scheduling alone. Returns "" on success, else why not (the loop still runs).
std::string use_realtime_priority(int priority);

}  // namespace robus::sai
