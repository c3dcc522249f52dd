// The tape's memory: a bump allocator whose blocks are kept across Reset(), so that recording
// the same-shaped graph again allocates no heap memory.
#ifndef DYNID_AD_ARENA_H_
#define DYNID_AD_ARENA_H_

#include <cstddef>
#include <memory>
#include <vector>

namespace dynid::ad {

// Bump allocator of Scalars in blocks whose addresses never move. Allocations are aligned
// to 64 bytes. Reset() rewinds to the first block and keeps all blocks, so an identical
// sequence of requests after Reset() is served without touching the heap.
template <typename Scalar>
class Arena {
 public:
  explicit Arena(std::size_t block_scalars = std::size_t{1} << 16);
  Arena(const Arena&) = delete;
  Arena& operator=(const Arena&) = delete;

  // Uninitialised storage for n Scalars (n may be 0: returns a valid non-null pointer).
  Scalar* Allocate(std::size_t n);
  void Reset();
  // Bytes obtained from the heap so far (grows only when a request does not fit).
  std::size_t capacity_bytes() const;
  std::size_t num_blocks() const { return blocks_.size(); }

 private:
  struct AlignedDelete {
    void operator()(Scalar* p) const;
  };
  struct Block {
    std::unique_ptr<Scalar, AlignedDelete> data;
    std::size_t size = 0;
  };
  std::size_t block_scalars_;
  std::vector<Block> blocks_;
  std::size_t current_ = 0;  // index of the block being filled
  std::size_t used_ = 0;     // Scalars used in blocks_[current_]
};

}  // namespace dynid::ad

#endif  // DYNID_AD_ARENA_H_
