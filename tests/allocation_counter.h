#pragma once
// Counts heap allocations made by this thread while an AllocationCounter is alive. The global
// operator new replacement lives in tests/test_allocation_counter.cpp (one per test binary).
#include <cstddef>

namespace robus::test {

class AllocationCounter {
 public:
  AllocationCounter();
  ~AllocationCounter();
  AllocationCounter(const AllocationCounter&) = delete;
  AllocationCounter& operator=(const AllocationCounter&) = delete;
  std::size_t count() const;

 private:
  std::size_t start_;
  bool was_counting_;
};

}  // namespace robus::test
