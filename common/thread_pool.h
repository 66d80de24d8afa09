// A persistent pool of worker threads for the NE farm: threads are created once, and each
// parallel_for hands out task indices to the workers and the calling thread. Dispatch allocates
// nothing (a function pointer and a context, no std::function), so a warm multi-mode solve stays
// allocation-free. Each task must be independent of the others: then results do not depend on the
// thread count or on which thread ran which task.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <thread>
#include <vector>

namespace mpog {

class ThreadPool {
 public:
  // `threads` >= 1 counts the calling thread: ThreadPool(1) runs everything inline.
  // Throws std::invalid_argument otherwise.
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return static_cast<int>(workers_.size()) + 1; }

  // Runs task(i) for every i in [0, n) and returns when all have finished. Not reentrant: call it
  // from one thread at a time.
  template <class F>
  void parallel_for(int n, F&& task) {
    using Fn = std::remove_reference_t<F>;
    run(
        n, [](void* ctx, int i) { (*static_cast<Fn*>(ctx))(i); }, static_cast<void*>(&task));
  }

 private:
  using TaskFn = void (*)(void*, int);
  void run(int n, TaskFn fn, void* ctx);
  void worker_loop();
  void drain();

  std::vector<std::thread> workers_;
  std::mutex mutex_;
  std::condition_variable start_cv_;
  std::condition_variable done_cv_;
  uint64_t generation_ = 0;
  bool stop_ = false;
  TaskFn fn_ = nullptr;
  void* ctx_ = nullptr;
  int n_ = 0;
  std::atomic<int> next_{0};
  int finished_ = 0;
  int active_workers_ = 0;
};

}  // namespace mpog
