// The test binary's global operator new: counts allocations on threads that asked for it, so
// tests can prove a hot loop allocates nothing (the 1 kHz control cycle).
#include <gtest/gtest.h>

#include <cstdlib>
#include <new>
#include <vector>

#include "allocation_counter.h"

namespace {
thread_local bool g_counting = false;
thread_local std::size_t g_allocations = 0;

void* counted_alloc(std::size_t size) {
  if (g_counting) ++g_allocations;
  if (size == 0) size = 1;
  void* p = std::malloc(size);
  if (!p) throw std::bad_alloc();
  return p;
}
}  // namespace

void* operator new(std::size_t size) { return counted_alloc(size); }
void* operator new[](std::size_t size) { return counted_alloc(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_allocations;
  return std::malloc(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept {
  if (g_counting) ++g_allocations;
  return std::malloc(size ? size : 1);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

namespace robus::test {
AllocationCounter::AllocationCounter() : start_(g_allocations), was_counting_(g_counting) { g_counting = true; }
AllocationCounter::~AllocationCounter() { g_counting = was_counting_; }
std::size_t AllocationCounter::count() const { return g_allocations - start_; }
}  // namespace robus::test

TEST(AllocationCounter, CountsThisThreadsAllocations) {
  robus::test::AllocationCounter counter;
  std::vector<int> v(100);
  EXPECT_GE(counter.count(), 1u);
  const std::size_t before = counter.count();
  v[3] = 4;
  EXPECT_EQ(counter.count(), before);
}
