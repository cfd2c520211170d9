// The shared parallel loops: every item once, the fixed split of parallel_parts, and a worker's
// exception brought back to the caller (the lowest failing item's) instead of std::terminate.
#include <gtest/gtest.h>

#include <atomic>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "core/parallel_for.h"

namespace robus {
namespace {

TEST(CoreParallelFor, RunsEveryItemOnceAtAnyThreadCount) {
  for (int threads : {1, 2, 3, 8, 0}) {
    std::vector<std::atomic<int>> hits(1000);
    parallel_for(hits.size(), threads, [&](std::size_t i) { hits[i].fetch_add(1); });
    for (std::size_t i = 0; i < hits.size(); ++i) ASSERT_EQ(hits[i].load(), 1) << "item " << i << ", " << threads << " threads";
  }
  parallel_for(0, 4, [](std::size_t) { FAIL() << "no items: body must not run"; });
}

TEST(CoreParallelFor, GivesEachWorkerItsOwnIndex) {
  std::vector<int> per_worker(3, 0);  // worker-private counters: no atomics needed
  parallel_for(300, 3, [&](std::size_t, int worker) {
    ASSERT_GE(worker, 0);
    ASSERT_LT(worker, 3);
    ++per_worker[static_cast<std::size_t>(worker)];
  });
  EXPECT_EQ(per_worker[0] + per_worker[1] + per_worker[2], 300);
}

TEST(CoreParallelFor, RethrowsTheLowestFailingItemOnTheCaller) {
  for (int threads : {1, 2, 4}) {
    try {
      parallel_for(200, threads, [](std::size_t i) {
        if (i == 150 || i == 37 || i == 90) throw std::runtime_error("item " + std::to_string(i));
      });
      FAIL() << "no exception with " << threads << " threads";
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "item 37") << threads << " threads";
    }
  }
}

TEST(CoreParallelFor, StopsHandingOutWorkAfterAFailure) {
  std::atomic<std::size_t> ran{0};
  EXPECT_THROW(parallel_for(100000, 2,
                            [&](std::size_t i) {
                              ran.fetch_add(1);
                              if (i == 10) throw std::logic_error("stop");
                            }),
               std::logic_error);
  EXPECT_LT(ran.load(), 100000u);
}

TEST(CoreParallelParts, SplitsTheRangeTheSameWayWhoeverRunsIt) {
  // 10 items in 3 parts: [0,3) [3,6) [6,10), part k on worker k, worker 0 the caller.
  std::vector<std::pair<std::size_t, std::size_t>> ranges(3);
  std::vector<std::thread::id> ids(3);
  parallel_parts(10, 3, [&](std::size_t b, std::size_t e, int k) {
    ranges[static_cast<std::size_t>(k)] = {b, e};
    ids[static_cast<std::size_t>(k)] = std::this_thread::get_id();
  });
  EXPECT_EQ(ranges[0], std::make_pair(std::size_t{0}, std::size_t{3}));
  EXPECT_EQ(ranges[1], std::make_pair(std::size_t{3}, std::size_t{6}));
  EXPECT_EQ(ranges[2], std::make_pair(std::size_t{6}, std::size_t{10}));
  EXPECT_EQ(ids[0], std::this_thread::get_id());
  EXPECT_NE(ids[1], std::this_thread::get_id());
  // More parts than items: one item per part.
  std::atomic<int> parts{0};
  parallel_parts(2, 8, [&](std::size_t b, std::size_t e, int) {
    EXPECT_EQ(e - b, 1u);
    parts.fetch_add(1);
  });
  EXPECT_EQ(parts.load(), 2);
}

TEST(CoreParallelParts, RethrowsTheLowestFailingPart) {
  try {
    parallel_parts(100, 4, [](std::size_t b, std::size_t, int k) {
      if (k >= 1) throw std::invalid_argument("part starting at " + std::to_string(b));
    });
    FAIL() << "no exception";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "part starting at 25");
  }
}

}  // namespace
}  // namespace robus
