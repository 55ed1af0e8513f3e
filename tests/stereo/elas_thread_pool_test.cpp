// The ELAS fork-join pool: every task runs once, and a task that throws neither ends a worker
// thread (which would terminate the process) nor leaves the pool unusable.

#include <atomic>
#include <stdexcept>
#include <vector>

#include <gtest/gtest.h>

#include "stereo/elas_thread_pool.h"

namespace rovdepth::stereo::elas {
namespace {

TEST(ElasThreadPool, RunsEveryTaskOnce) {
  ThreadPool pool(3);
  std::vector<std::atomic<int>> runs(100);
  pool.Run(100, [&](int task, int) { ++runs[task]; });
  for (int task = 0; task < 100; ++task) EXPECT_EQ(runs[task].load(), 1) << "task " << task;
}

TEST(ElasThreadPool, AThrowingTaskReachesTheCallerAndThePoolGoesOn) {
  for (int threads : {1, 3}) {
    ThreadPool pool(threads);
    std::atomic<int> ran{0};
    try {
      pool.Run(64, [&](int task, int) {
        ++ran;
        if (task == 5) throw std::runtime_error("task 5 failed");
      });
      ADD_FAILURE() << "no exception with " << threads << " threads";
    } catch (const std::runtime_error& error) {
      EXPECT_STREQ(error.what(), "task 5 failed");
    }
    EXPECT_GE(ran.load(), 1);
    std::atomic<int> after{0};
    pool.Run(64, [&](int, int) { ++after; });
    EXPECT_EQ(after.load(), 64) << "the pool is unusable after a failed run (" << threads
                                << " threads)";
  }
}

}  // namespace
}  // namespace rovdepth::stereo::elas
