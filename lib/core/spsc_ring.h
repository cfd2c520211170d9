#pragma once
// A bounded single-producer single-consumer queue of preallocated slots, for handing data out
// of the control cycle to another thread: the producer never waits and never allocates (a full
// queue refuses, and the producer counts the drop), the consumer takes slots in order. Slots
// are written in place (claim, fill, commit) so large payloads (image pixels) are copied once
// into storage reserved up front.
#include <atomic>
#include <cstddef>
#include <vector>

namespace robus {

template <typename T>
class SpscRing {
 public:
  // `capacity` slots, each made by `make()` before any producer or consumer runs.
  template <typename Make>
  SpscRing(std::size_t capacity, Make make) {
    slots_.reserve(capacity + 1);
    for (std::size_t i = 0; i < capacity + 1; ++i) slots_.push_back(make());  // one slot stays empty
  }
  std::size_t capacity() const { return slots_.size() - 1; }

  // Producer: the slot to fill, or null when the queue is full. commit() makes it visible.
  T* claim() {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (advance(head) == tail_.load(std::memory_order_acquire)) return nullptr;
    return &slots_[head];
  }
  void commit() { head_.store(advance(head_.load(std::memory_order_relaxed)), std::memory_order_release); }

  // Consumer: the oldest filled slot, or null when empty. pop() gives it back to the producer.
  T* front() {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    if (tail == head_.load(std::memory_order_acquire)) return nullptr;
    return &slots_[tail];
  }
  void pop() { tail_.store(advance(tail_.load(std::memory_order_relaxed)), std::memory_order_release); }

 private:
  std::size_t advance(std::size_t i) const { return i + 1 == slots_.size() ? 0 : i + 1; }
  std::vector<T> slots_;
  std::atomic<std::size_t> head_{0};  // next slot the producer fills
  std::atomic<std::size_t> tail_{0};  // next slot the consumer takes
};

}  // namespace robus
