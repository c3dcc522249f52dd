#include "dynid/ad/parallel.h"

namespace dynid::ad {

namespace {
// Spin this many times before sleeping on the atomic (a futex): a bidirectional step hands
// work over every few microseconds, far less than a futex wake-up costs.
constexpr int kSpins = 20000;
}  // namespace

ParallelWorker::ParallelWorker() : thread_([this] { Loop(); }) {}

ParallelWorker::~ParallelWorker() {
  stop_.store(true, std::memory_order_release);
  posted_.fetch_add(1, std::memory_order_acq_rel);
  posted_.notify_one();
  thread_.join();
}

void ParallelWorker::Start(void (*fn)(void*), void* context) {
  fn_ = fn;
  context_ = context;
  posted_.fetch_add(1, std::memory_order_release);
  posted_.notify_one();
}

void ParallelWorker::Wait() {
  const unsigned target = posted_.load(std::memory_order_relaxed);
  for (int i = 0; i < kSpins; ++i) {
    if (finished_.load(std::memory_order_acquire) == target) return;
  }
  unsigned seen = finished_.load(std::memory_order_acquire);
  while (seen != target) {
    finished_.wait(seen, std::memory_order_acquire);
    seen = finished_.load(std::memory_order_acquire);
  }
}

void ParallelWorker::Loop() {
  unsigned done = 0;
  for (;;) {
    unsigned posted = posted_.load(std::memory_order_acquire);
    for (int i = 0; i < kSpins && posted == done; ++i) {
      posted = posted_.load(std::memory_order_acquire);
    }
    while (posted == done) {
      posted_.wait(done, std::memory_order_acquire);
      posted = posted_.load(std::memory_order_acquire);
    }
    if (stop_.load(std::memory_order_acquire)) return;
    fn_(context_);
    done = posted;
    finished_.store(done, std::memory_order_release);
    finished_.notify_one();
  }
}

}  // namespace dynid::ad
