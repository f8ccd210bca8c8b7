// The inter-stage queues: SpscRing (order, exact capacity, two threads),
// LatestSlot (newest wins, every replacement counted) and Doorbell (no
// lost wake-up). The two-thread cases are what the TSan build checks.
#include <atomic>
#include <thread>

#include <gtest/gtest.h>

#include "pipeline/live/spsc_ring.h"

namespace motiontrack {

TEST(SpscRing, KeepsOrderAndExactCapacity) {
  SpscRing<int> q(3);
  EXPECT_EQ(q.capacity(), 3u);
  EXPECT_FALSE(q.try_pop());
  for (int i = 0; i < 3; ++i) {
    int v = i;
    EXPECT_TRUE(q.try_push(v));
  }
  int extra = 99;
  EXPECT_FALSE(q.try_push(extra)) << "a ring of 3 holds 3";
  EXPECT_EQ(extra, 99) << "a refused value is left to the caller";
  EXPECT_EQ(q.depth(), 3u);
  for (int i = 0; i < 3; ++i)
    EXPECT_EQ(*q.try_pop(), i);
  EXPECT_FALSE(q.has_data());
  EXPECT_TRUE(q.has_room());
}

TEST(SpscRing, MovesOnlyTypes) {
  SpscRing<std::unique_ptr<int>> q(1);
  auto p = std::make_unique<int>(7);
  ASSERT_TRUE(q.try_push(p));
  EXPECT_EQ(p, nullptr);
  EXPECT_EQ(**q.try_pop(), 7);
}

TEST(SpscRing, TwoThreadsSeeEveryValueInOrder) {
  SpscRing<std::unique_ptr<uint64_t>> q(4);
  constexpr uint64_t kCount = 200000;
  std::thread producer([&] {
    for (uint64_t i = 0; i < kCount; ++i) {
      auto v = std::make_unique<uint64_t>(i);
      while (!q.try_push(v))
        std::this_thread::yield();
    }
  });
  uint64_t expected = 0;
  while (expected < kCount) {
    if (auto v = q.try_pop()) {
      ASSERT_EQ(**v, expected); // the contents written before the push are seen
      ++expected;
    } else {
      std::this_thread::yield();
    }
  }
  producer.join();
  EXPECT_FALSE(q.has_data());
}

TEST(LatestSlot, NewestWinsAndReplacementsAreCounted) {
  LatestSlot<int> slot;
  EXPECT_FALSE(slot.put(std::make_unique<int>(1)));
  EXPECT_TRUE(slot.put(std::make_unique<int>(2))) << "1 was never taken: a drop";
  EXPECT_EQ(*slot.take(), 2);
  EXPECT_EQ(slot.take(), nullptr);
}

TEST(LatestSlot, TwoThreadsTakePlusDropsEqualsPuts) {
  LatestSlot<int> slot;
  constexpr int kCount = 100000;
  std::atomic<int> drops{0};
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (int i = 0; i < kCount; ++i)
      drops += slot.put(std::make_unique<int>(i));
    done = true;
  });
  int taken = 0, last = -1;
  for (;;) {
    const bool finished = done.load();
    if (auto v = slot.take()) {
      ASSERT_GT(*v, last) << "frames come out in order, stale ones skipped";
      last = *v;
      ++taken;
    } else if (finished) {
      break;
    }
  }
  producer.join();
  EXPECT_EQ(taken + drops.load(), kCount);
  EXPECT_EQ(last, kCount - 1) << "the newest frame is never the one dropped";
}

TEST(Doorbell, WakesAWaiterRungAfterItsScan) {
  Doorbell bell;
  std::atomic<bool> work{false}, woke{false};
  std::thread waiter([&] {
    for (;;) {
      const uint32_t seen = bell.epoch();
      if (work.load()) {
        woke = true;
        return;
      }
      bell.wait(seen);
    }
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  work = true;
  bell.ring();
  waiter.join(); // would hang on a lost wake-up
  EXPECT_TRUE(woke.load());
}

} // namespace motiontrack
