#include "dynid/ad/parallel.h"

#include <algorithm>
#include <chrono>

namespace dynid::ad {
namespace {

inline void CpuRelax() {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

// Waits up to `microseconds` for done() to hold without sleeping; returns whether it does.
// The first kPureSpinMicroseconds busy-wait; after that every round yields the core, so that
// on a loaded machine a waiting side does not eat the time slice of the side it waits for
// (pure spinning made a two-thread training step 25x slower beside a compiler).
constexpr int kPureSpinMicroseconds = 50;
template <typename Done>
bool SpinFor(int microseconds, Done done) {
  if (microseconds <= 0) return done();
  const auto start = std::chrono::steady_clock::now();
  const auto pure =
      start + std::chrono::microseconds(std::min(microseconds, kPureSpinMicroseconds));
  const auto deadline = start + std::chrono::microseconds(microseconds);
  for (;;) {
    for (int i = 0; i < 64; ++i) {
      if (done()) return true;
      CpuRelax();
    }
    const auto now = std::chrono::steady_clock::now();
    if (now > deadline) return done();
    if (now > pure) std::this_thread::yield();
  }
}

}  // namespace

ParallelWorker::ParallelWorker(int spin_microseconds)
    : spin_microseconds_(spin_microseconds < 0 ? 0 : spin_microseconds),
      thread_([this] { Loop(); }) {}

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
  bool wake;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    posted_.fetch_add(1, std::memory_order_release);
    wake = worker_sleeping_;
  }
  if (wake) work_cv_.notify_one();
}

void ParallelWorker::Wait() {
  const unsigned target = posted_.load(std::memory_order_relaxed);
  unsigned unclaimed = target - 1;
  if (taken_.compare_exchange_strong(unclaimed, target, std::memory_order_acq_rel)) {
    fn_(context_);  // the worker had not started it: run it here
    return;
  }
  auto done = [&] { return finished_.load(std::memory_order_acquire) == target; };
  if (SpinFor(spin_microseconds_, done)) return;
  std::unique_lock<std::mutex> lock(mutex_);
  caller_sleeping_ = true;
  done_cv_.wait(lock, done);
  caller_sleeping_ = false;
}

void ParallelWorker::Loop() {
  unsigned done = 0;
  for (;;) {
    unsigned posted = 0;
    auto has_work = [&] {
      posted = posted_.load(std::memory_order_acquire);
      return posted != done;
    };
    if (!SpinFor(spin_microseconds_, has_work)) {
      std::unique_lock<std::mutex> lock(mutex_);
      worker_sleeping_ = true;
      work_cv_.wait(lock, has_work);
      worker_sleeping_ = false;
    }
    if (stop_.load(std::memory_order_acquire)) return;
    done = posted;
    unsigned unclaimed = posted - 1;
    if (!taken_.compare_exchange_strong(unclaimed, posted, std::memory_order_acq_rel)) {
      continue;  // the caller took it back
    }
    fn_(context_);
    bool wake;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      finished_.store(done, std::memory_order_release);
      wake = caller_sleeping_;
    }
    if (wake) done_cv_.notify_one();
  }
}

}  // namespace dynid::ad
