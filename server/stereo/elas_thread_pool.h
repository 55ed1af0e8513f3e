#pragma once
// A fork-join pool for the ELAS stages: the workers live as long as the matcher, so a frame
// starts no thread and allocates nothing. Run(tasks, f) calls f(task, worker) once for every task
// in 0..tasks-1 (the calling thread is worker 0) and returns when all are done. If a task throws,
// the tasks not yet taken are skipped and Run rethrows the first exception once all are done. Tasks
// are taken in any order by any worker: a stage stays deterministic by writing disjoint outputs per
// task and keeping per-worker scratch free of results.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <mutex>
#include <thread>
#include <type_traits>
#include <vector>

namespace rovdepth::stereo::elas {

class ThreadPool {
 public:
  explicit ThreadPool(int threads);  // threads >= 1; threads - 1 workers are started
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int threads() const { return static_cast<int>(workers_.size()) + 1; }

  template <typename F>
  void Run(int tasks, F&& f) {
    auto trampoline = [](void* context, int task, int worker) {
      (*static_cast<std::remove_reference_t<F>*>(context))(task, worker);
    };
    RunErased(tasks, trampoline, const_cast<void*>(static_cast<const void*>(&f)));
  }

 private:
  using TaskFunction = void (*)(void* context, int task, int worker);
  void RunErased(int tasks, TaskFunction function, void* context);
  void DrainTasks(int worker);
  void WorkerLoop(int worker);

  std::mutex mutex_;
  std::condition_variable work_ready_;
  std::condition_variable work_done_;
  uint64_t generation_ = 0;
  int busy_workers_ = 0;
  bool stop_ = false;
  TaskFunction function_ = nullptr;
  void* context_ = nullptr;
  int tasks_ = 0;
  std::atomic<int> next_task_{0};
  std::exception_ptr failure_;  // the first exception of the current Run
  std::vector<std::thread> workers_;
};

}  // namespace rovdepth::stereo::elas
