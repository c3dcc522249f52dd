// A persistent helper thread for running two independent pieces of work at once (the two
// directions of a bidirectional RNN), without creating a thread or allocating per call.
#ifndef DYNID_AD_PARALLEL_H_
#define DYNID_AD_PARALLEL_H_

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <type_traits>

namespace dynid::ad {

class ParallelWorker {
 public:
  // `spin_microseconds`: how long each side busy-waits for the other before sleeping; 0 always
  // sleeps. A training step hands work over twice every few hundred microseconds, and waking a
  // sleeping thread costs tens of microseconds on a virtual machine (futex + IPI): the default
  // keeps the helper spinning through a whole step.
  explicit ParallelWorker(int spin_microseconds = kDefaultSpinMicroseconds);
  ~ParallelWorker();
  ParallelWorker(const ParallelWorker&) = delete;
  ParallelWorker& operator=(const ParallelWorker&) = delete;

  // Runs on_worker() on the helper thread and on_caller() on the calling thread; returns
  // when both have finished. If the helper has not picked on_worker() up by the time
  // on_caller() is done (it is descheduled on a loaded machine, or asleep), the caller runs it
  // itself: a loaded machine then costs the parallelism, never more. The two halves must write
  // disjoint data; which thread runs a half never changes its result. Both must not throw.
  // Not re-entrant: one Run() at a time.
  template <typename A, typename B>
  void Run(A&& on_worker, B&& on_caller) {
    using Fn = std::remove_reference_t<A>;
    Start([](void* f) { (*static_cast<Fn*>(f))(); }, static_cast<void*>(&on_worker));
    on_caller();
    Wait();
  }

 private:
  void Start(void (*fn)(void*), void* context);
  void Wait();
  void Loop();

  static constexpr int kDefaultSpinMicroseconds = 2000;

  // Sleeping goes through a mutex and two condition variables, with every store the sleeper
  // waits for made under the mutex, so no wake-up is lost. (std::atomic::wait/notify_one of
  // GCC 12's libstdc++ lost one here: a training run hung with both threads asleep.)
  const int spin_microseconds_;
  std::mutex mutex_;
  std::condition_variable work_cv_;  // the worker waits for posted_ to change
  std::condition_variable done_cv_;  // the caller waits for finished_ to reach posted_
  void (*fn_)(void*) = nullptr;
  void* context_ = nullptr;
  std::atomic<unsigned> posted_{0};    // incremented by Start()
  std::atomic<unsigned> taken_{0};     // the last job claimed (by the worker, or taken back)
  std::atomic<unsigned> finished_{0};  // set to posted_ by the worker when done
  std::atomic<bool> stop_{false};
  // Who is asleep (under mutex_): a hand-off notifies only then, so the spinning path makes no
  // system call.
  bool worker_sleeping_ = false;
  bool caller_sleeping_ = false;
  std::thread thread_;
};

}  // namespace dynid::ad

#endif  // DYNID_AD_PARALLEL_H_
