#pragma once
// The one way robus spreads a loop over threads. A worker's exception never ends the process
// (std::terminate): it is caught, the other workers stop taking work, and once every thread has
// joined the exception of the LOWEST failing item (or part) is rethrown on the caller, so the
// error a user sees does not depend on thread timing. The calling thread is always worker 0, so
// work it does (progress bars, logging) stays on the caller.
//
// Two schedules:
//  - parallel_for: items taken in index order from a shared counter (dynamic; for independent
//    items of uneven cost: images, rows, queries).
//  - parallel_parts: `parts` contiguous ranges fixed by the count alone, part k =
//    [count*k/parts, count*(k+1)/parts) on worker k (static; compounding relies on it: each slab
//    of the volume is written by one worker, frames in order, so the volume does not depend on
//    scheduling).
#include <algorithm>
#include <atomic>
#include <cstddef>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace robus {

// `requested` threads if positive, else the hardware's; at least 1, at most `work_items` (when
// there is any work) and at most 256.
inline int resolve_threads(int requested, std::size_t work_items = std::numeric_limits<std::size_t>::max()) {
  int n = requested > 0 ? requested : static_cast<int>(std::thread::hardware_concurrency());
  n = std::clamp(n, 1, 256);
  if (work_items > 0 && work_items < static_cast<std::size_t>(n)) n = static_cast<int>(work_items);
  return n;
}

namespace parallel_detail {

// The failure with the lowest index wins; later items are not started once one failed.
class FirstFailure {
 public:
  bool failed_before(std::size_t index) const { return index > lowest_.load(std::memory_order_relaxed); }
  void record(std::size_t index, std::exception_ptr e) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (index < lowest_.load(std::memory_order_relaxed)) {
      lowest_.store(index, std::memory_order_relaxed);
      error_ = std::move(e);
    }
  }
  void rethrow() const {
    if (error_) std::rethrow_exception(error_);
  }

 private:
  std::atomic<std::size_t> lowest_{std::numeric_limits<std::size_t>::max()};
  std::mutex mutex_;
  std::exception_ptr error_;
};

template <typename Worker>
void run_workers(int threads, Worker&& worker) {
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(threads > 1 ? threads - 1 : 0));
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, t);
  worker(0);
  for (auto& th : pool) th.join();
}

}  // namespace parallel_detail

// body(i) -- or body(i, worker) for per-worker scratch state, worker in [0, threads) -- for every
// i in [0, count) on up to `threads` workers (resolve_threads). Rethrows the lowest failing
// item's exception after all workers joined; items after it may not have run.
template <typename Body>
void parallel_for(std::size_t count, int threads, Body&& body) {
  if (count == 0) return;
  const int n = resolve_threads(threads, count);
  parallel_detail::FirstFailure failure;
  std::atomic<std::size_t> next{0};
  parallel_detail::run_workers(n, [&](int worker) {
    for (;;) {
      const std::size_t i = next.fetch_add(1, std::memory_order_relaxed);
      if (i >= count || failure.failed_before(i)) return;
      try {
        if constexpr (std::is_invocable_v<Body&, std::size_t, int>)
          body(i, worker);
        else
          body(i);
      } catch (...) {
        failure.record(i, std::current_exception());
      }
    }
  });
  failure.rethrow();
}

// body(begin, end, part) for the `parts` fixed contiguous ranges of [0, count) (parts clamped to
// [1, count]), part k on worker k. Rethrows the lowest failing part's exception after all joined.
template <typename Body>
void parallel_parts(std::size_t count, int parts, Body&& body) {
  if (count == 0) return;
  const int n = resolve_threads(parts, count);
  parallel_detail::FirstFailure failure;
  parallel_detail::run_workers(n, [&](int k) {
    const std::size_t begin = count * static_cast<std::size_t>(k) / static_cast<std::size_t>(n);
    const std::size_t end = count * static_cast<std::size_t>(k + 1) / static_cast<std::size_t>(n);
    try {
      body(begin, end, k);
    } catch (...) {
      failure.record(static_cast<std::size_t>(k), std::current_exception());
    }
  });
  failure.rethrow();
}

}  // namespace robus
