#include "common/thread_pool.h"

#include "common/check.h"

namespace mpog {

ThreadPool::ThreadPool(int threads) {
  MPOG_THROW_UNLESS(threads >= 1, "thread count must be >= 1, got " << threads);
  workers_.reserve(static_cast<size_t>(threads - 1));
  for (int i = 0; i + 1 < threads; ++i) workers_.emplace_back([this] { worker_loop(); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (std::thread& w : workers_) w.join();
}

void ThreadPool::drain() {
  int done = 0;
  for (int i = next_.fetch_add(1); i < n_; i = next_.fetch_add(1)) {
    fn_(ctx_, i);
    ++done;
  }
  if (done > 0) {
    std::lock_guard<std::mutex> lock(mutex_);
    finished_ += done;
  }
}

void ThreadPool::run(int n, TaskFn fn, void* ctx) {
  if (n <= 0) return;
  if (workers_.empty() || n == 1) {
    for (int i = 0; i < n; ++i) fn(ctx, i);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mutex_);
    fn_ = fn;
    ctx_ = ctx;
    n_ = n;
    next_.store(0);
    finished_ = 0;
    active_workers_ = static_cast<int>(workers_.size());
    ++generation_;
  }
  start_cv_.notify_all();
  drain();
  std::unique_lock<std::mutex> lock(mutex_);
  // Wait for every task and for every worker to have left this job (so the next job's counters
  // cannot be touched by a straggler of this one).
  done_cv_.wait(lock, [this] { return finished_ == n_ && active_workers_ == 0; });
}

void ThreadPool::worker_loop() {
  uint64_t seen = 0;
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      start_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
    }
    drain();
    {
      std::lock_guard<std::mutex> lock(mutex_);
      --active_workers_;
    }
    done_cv_.notify_one();
  }
}

}  // namespace mpog
