// The persistent worker runs both halves, many times, with results visible to the caller.
#include "dynid/ad/parallel.h"

#include <thread>

#include <gtest/gtest.h>

namespace dynid::ad {
namespace {

TEST(ParallelWorkerTest, RunsBothHalvesOnTwoThreads) {
  ParallelWorker worker;
  std::thread::id worker_id, caller_id;
  long a = 0, b = 0;
  for (int i = 0; i < 10000; ++i) {
    worker.Run(
        [&] {
          a += i;
          worker_id = std::this_thread::get_id();
        },
        [&] {
          b += 2 * i;
          caller_id = std::this_thread::get_id();
        });
  }
  EXPECT_EQ(a, 49995000);
  EXPECT_EQ(b, 2 * 49995000);
  EXPECT_NE(worker_id, caller_id);
  EXPECT_EQ(caller_id, std::this_thread::get_id());
}

TEST(ParallelWorkerTest, DestroysWhileIdle) {
  for (int i = 0; i < 20; ++i) {
    ParallelWorker worker;
    int x = 0;
    worker.Run([&] { x = 1; }, [] {});
    EXPECT_EQ(x, 1);
  }
}

}  // namespace
}  // namespace dynid::ad
