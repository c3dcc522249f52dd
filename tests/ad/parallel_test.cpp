// The persistent worker runs both halves, many times, with results visible to the caller.
#include "dynid/ad/parallel.h"

#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <future>
#include <thread>

#include <gtest/gtest.h>

namespace dynid::ad {
namespace {

TEST(ParallelWorkerTest, RunsBothHalvesOnTwoThreads) {
  ParallelWorker worker;
  std::thread::id worker_id, caller_id;
  long a = 0, b = 0;
  for (int i = 0; i < 10000; ++i) {
    std::atomic<bool> started{false};
    worker.Run(
        [&] {
          started.store(true);
          a += i;
          worker_id = std::this_thread::get_id();
        },
        [&] {
          b += 2 * i;
          caller_id = std::this_thread::get_id();
          // Keep the caller busy until the helper has its half (else the caller takes it back).
          while (!started.load()) std::this_thread::yield();
        });
  }
  EXPECT_EQ(a, 49995000);
  EXPECT_EQ(b, 2 * 49995000);
  EXPECT_NE(worker_id, caller_id);
  EXPECT_EQ(caller_id, std::this_thread::get_id());
}

// With a helper that always sleeps between jobs and a caller half that takes no time, the
// caller takes the helper's half back (a wake-up takes microseconds); every half still runs
// exactly once, on one thread or the other.
TEST(ParallelWorkerTest, CallerTakesBackAnUnstartedHalf) {
  ParallelWorker worker(0);
  const std::thread::id caller = std::this_thread::get_id();
  long a = 0, b = 0, taken_back = 0;
  for (int i = 0; i < 10000; ++i) {
    worker.Run(
        [&] {
          a += i;
          if (std::this_thread::get_id() == caller) ++taken_back;
        },
        [&] { b += i; });
  }
  EXPECT_EQ(a, 49995000);
  EXPECT_EQ(b, 49995000);
  EXPECT_GT(taken_back, 0);
  std::printf("halves taken back by the caller: %ld of 10000\n", taken_back);
}

TEST(ParallelWorkerTest, DestroysWhileIdle) {
  for (int i = 0; i < 20; ++i) {
    ParallelWorker worker;
    int x = 0;
    worker.Run([&] { x = 1; }, [] {});
    EXPECT_EQ(x, 1);
  }
}

// Every hand-off through the sleeping path (no spinning), and mixtures of spin counts, many
// thousands of times: a lost wake-up would leave both threads asleep (it happened with
// std::atomic::wait in a 60-epoch training run). Watched from a third thread, so a hang fails
// the test instead of stalling the suite.
TEST(ParallelWorkerTest, NoLostWakeUpsWhenSleeping) {
  for (int spins : {0, 1, 50}) {  // microseconds of spinning before sleeping
    auto run = std::async(std::launch::async, [spins] {
      ParallelWorker worker(spins);
      long a = 0, b = 0;
      for (int i = 0; i < 20000; ++i) {
        // Every other job the caller waits until the helper has its half, so the helper must
        // wake up and run it (else the caller would take the half back).
        std::atomic<bool> started{false};
        worker.Run(
            [&] {
              started.store(true);
              a += 1;
            },
            [&] {
              b += 1;
              while (i % 2 == 0 && !started.load()) std::this_thread::yield();
            });
      }
      return a + b;
    });
    if (run.wait_for(std::chrono::seconds(60)) != std::future_status::ready) {
      // The hung threads cannot be joined: report and end the program (a failed test).
      std::fprintf(stderr, "ParallelWorker hand-offs hung with spins = %d\n", spins);
      std::fflush(stderr);
      std::_Exit(1);
    }
    EXPECT_EQ(run.get(), 40000) << "spins = " << spins;
  }
}

}  // namespace
}  // namespace dynid::ad
