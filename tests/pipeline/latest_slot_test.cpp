#include <chrono>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "pipeline/latest_slot.h"

namespace rovdepth::pipeline {
namespace {
using namespace std::chrono_literals;

TEST(LatestSlot, NewestValueWinsAndDropsAreCounted) {
  LatestSlot<int> slot;
  int value = 1;
  EXPECT_FALSE(slot.Put(value));
  value = 2;
  EXPECT_TRUE(slot.Put(value));  // 1 was never taken
  int out = 0;
  ASSERT_TRUE(slot.Take(out, std::chrono::steady_clock::now() + 10ms));
  EXPECT_EQ(out, 2);
  EXPECT_EQ(slot.drops(), 1u);
  EXPECT_FALSE(slot.Take(out, std::chrono::steady_clock::now() + 10ms));  // empty again
}

TEST(LatestSlot, BuffersCirculateInsteadOfBeingReallocated) {
  LatestSlot<std::vector<int>> slot;
  std::vector<int> producer(1000, 7);
  const int* first_buffer = producer.data();
  slot.Put(producer);
  std::vector<int> consumer;
  ASSERT_TRUE(slot.Take(consumer, std::chrono::steady_clock::now() + 10ms));
  EXPECT_EQ(consumer.data(), first_buffer);  // moved by swap, not copied
}

TEST(LatestSlot, TakeWakesOnPutAndOnClose) {
  LatestSlot<int> slot;
  std::thread producer([&] {
    std::this_thread::sleep_for(20ms);
    int v = 5;
    slot.Put(v);
  });
  int out = 0;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_TRUE(slot.Take(out, start + 2s));
  EXPECT_LT(std::chrono::steady_clock::now() - start, 1s);
  producer.join();
  std::thread closer([&] {
    std::this_thread::sleep_for(20ms);
    slot.Close();
  });
  EXPECT_FALSE(slot.Take(out, std::chrono::steady_clock::now() + 2s));
  closer.join();
}

}  // namespace
}  // namespace rovdepth::pipeline
