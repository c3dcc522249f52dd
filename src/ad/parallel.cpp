#include "dynid/ad/parallel.h"

namespace dynid::ad {

ParallelWorker::ParallelWorker(int spins)
    : spins_(spins < 0 ? 0 : spins), thread_([this] { Loop(); }) {}

ParallelWorker::~ParallelWorker() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_.store(true, std::memory_order_release);
    posted_.fetch_add(1, std::memory_order_acq_rel);
  }
  work_cv_.notify_one();
  thread_.join();
}

void ParallelWorker::Start(void (*fn)(void*), void* context) {
  fn_ = fn;
  context_ = context;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    posted_.fetch_add(1, std::memory_order_release);
  }
  work_cv_.notify_one();
}

void ParallelWorker::Wait() {
  const unsigned target = posted_.load(std::memory_order_relaxed);
  for (int i = 0; i < spins_; ++i) {
    if (finished_.load(std::memory_order_acquire) == target) return;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  done_cv_.wait(lock, [&] { return finished_.load(std::memory_order_acquire) == target; });
}

void ParallelWorker::Loop() {
  unsigned done = 0;
  for (;;) {
    unsigned posted = posted_.load(std::memory_order_acquire);
    for (int i = 0; i < spins_ && posted == done; ++i) {
      posted = posted_.load(std::memory_order_acquire);
    }
    if (posted == done) {
      std::unique_lock<std::mutex> lock(mutex_);
      work_cv_.wait(lock, [&] {
        posted = posted_.load(std::memory_order_acquire);
        return posted != done;
      });
    }
    if (stop_.load(std::memory_order_acquire)) return;
    fn_(context_);
    done = posted;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      finished_.store(done, std::memory_order_release);
    }
    done_cv_.notify_one();
  }
}

}  // namespace dynid::ad
