// The arena: 64-byte aligned allocations at addresses that never move, and a request sequence
// replayed after Reset() served from the same blocks (no heap growth).
#include "dynid/ad/arena.h"

#include <cstdint>

#include <gtest/gtest.h>

namespace dynid::ad {
namespace {

TEST(ArenaTest, AlignedStableAndReplayable) {
  Arena<float> arena(256);
  float* a = arena.Allocate(3);
  float* b = arena.Allocate(300);  // larger than a block: its own block
  float* c = arena.Allocate(10);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(a) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(b) % 64, 0u);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(c) % 64, 0u);
  const std::size_t blocks = arena.num_blocks();
  arena.Reset();
  EXPECT_EQ(arena.Allocate(3), a);
  EXPECT_EQ(arena.Allocate(300), b);
  EXPECT_EQ(arena.Allocate(10), c);
  EXPECT_EQ(arena.num_blocks(), blocks);
}

}  // namespace
}  // namespace dynid::ad
