// A bounded single-producer single-consumer ring: the queue between two
// stage threads of the live pipeline (one producer stage, one consumer
// stage, frames of a stream in order).
//
// Why hand-written rather than moodycamel's ReaderWriterQueue: the capacity
// is exact (a queue of 2 holds 2 frames, which is what bounds latency and
// makes "full" mean something for the drop and backpressure policies), the
// element type needs no default constructor tricks, and it is 60 lines whose
// memory orders are written down here. The multi-producer paths (detection
// jobs from any stream to any worker, results back) use moodycamel's
// ConcurrentQueue instead; see live_pipeline.h and live_stream.h.
//
// Ownership: the producer thread owns tail_ (it is the only writer), the
// consumer thread owns head_. Each reads the other's index to see whether
// there is room or data. A slot is written before tail_ is published
// (release) and read after the consumer loads tail_ (acquire), so the
// element's contents happen-before its use; symmetrically the consumer's
// move out of a slot happens-before the producer reuses it. try_push and
// try_pop never block and never allocate.
#pragma once

#include <atomic>
#include <cstddef>
#include <memory>
#include <optional>
#include <utility>

namespace motiontrack {

template <typename T> class SpscRing {
public:
  explicit SpscRing(size_t capacity)
      : capacity_(capacity + 1), slots_(std::make_unique<std::optional<T>[]>(capacity + 1)) {}

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  size_t capacity() const { return capacity_ - 1; }

  // Producer only. false when full (the value is left untouched).
  bool try_push(T& value) {
    // Own index: relaxed (only this thread writes it).
    const size_t tail = tail_.load(std::memory_order_relaxed);
    const size_t next = tail + 1 == capacity_ ? 0 : tail + 1;
    // acquire: the consumer's move out of slot `next` is complete before we
    // overwrite it.
    if (next == head_.load(std::memory_order_acquire))
      return false;
    slots_[tail].emplace(std::move(value));
    // release: the slot's contents are visible before the consumer sees it.
    tail_.store(next, std::memory_order_release);
    return true;
  }

  // Consumer only. std::nullopt when empty.
  std::optional<T> try_pop() {
    const size_t head = head_.load(std::memory_order_relaxed); // own index
    // acquire: pairs with the producer's release of tail_.
    if (head == tail_.load(std::memory_order_acquire))
      return std::nullopt;
    std::optional<T> out(std::move(*slots_[head]));
    slots_[head].reset();
    // release: the slot is free (and its old contents moved) before the
    // producer may reuse it.
    head_.store(head + 1 == capacity_ ? 0 : head + 1, std::memory_order_release);
    return out;
  }

  // Consumer only: is there an element (without taking it)?
  bool has_data() const {
    return head_.load(std::memory_order_relaxed) != tail_.load(std::memory_order_acquire);
  }
  // Producer only: is there room?
  bool has_room() const {
    const size_t tail = tail_.load(std::memory_order_relaxed);
    return (tail + 1 == capacity_ ? 0 : tail + 1) != head_.load(std::memory_order_acquire);
  }
  // Any thread, approximate (for metrics): elements queued.
  size_t depth() const {
    const size_t h = head_.load(std::memory_order_relaxed);
    const size_t t = tail_.load(std::memory_order_relaxed);
    return t >= h ? t - h : t + capacity_ - h;
  }

private:
  const size_t capacity_; // one slot stays empty to tell full from empty
  std::unique_ptr<std::optional<T>[]> slots_;
  // Each index on its own cache line: the producer writes tail_ on every
  // push and the consumer head_ on every pop; sharing a line would bounce it.
  alignas(64) std::atomic<size_t> head_{0};
  alignas(64) std::atomic<size_t> tail_{0};
};

// A one-slot mailbox where the newest value wins: a live source's capture
// thread puts every frame here without ever blocking, and the pipeline
// takes the latest when it is ready; a frame replaced before it was taken
// is a drop, counted by the caller from put()'s return.
template <typename T> class LatestSlot {
public:
  ~LatestSlot() { delete slot_.exchange(nullptr, std::memory_order_acquire); }

  // Any one producer. Returns true when an untaken value was replaced.
  bool put(std::unique_ptr<T> value) {
    // acq_rel: release publishes *value to the taker; acquire makes the old
    // value's contents safe to delete here.
    T* old = slot_.exchange(value.release(), std::memory_order_acq_rel);
    delete old;
    return old != nullptr;
  }
  // Any one consumer. nullptr when empty.
  std::unique_ptr<T> take() {
    // acquire: pairs with put()'s release.
    return std::unique_ptr<T>(slot_.exchange(nullptr, std::memory_order_acquire));
  }
  bool has_value() const { return slot_.load(std::memory_order_relaxed) != nullptr; }

private:
  std::atomic<T*> slot_{nullptr};
};

// Wakes a stage thread that found nothing to do: producers ring() after
// making work available, the stage thread reads epoch() before scanning
// its inputs and wait()s on that value if the scan found nothing, so a
// ring() between the scan and the wait is never lost (C++20 atomic wait:
// a futex, no mutex).
class Doorbell {
public:
  uint32_t epoch() const { return epoch_.load(std::memory_order_acquire); }
  void ring() {
    epoch_.fetch_add(1, std::memory_order_release);
    epoch_.notify_all();
  }
  void wait(uint32_t seen) const { epoch_.wait(seen, std::memory_order_acquire); }

private:
  std::atomic<uint32_t> epoch_{0};
};

} // namespace motiontrack
