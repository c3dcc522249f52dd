// The replacement operators live in their own translation unit: when GCC 12 sees the inlined
// malloc/free pair beside new/delete expressions it reports a false -Wmismatched-new-delete
// (sanitizer builds at -O1). Kept on malloc/free so AddressSanitizer still checks every block.
//
// Eigen allocates with malloc, not operator new (Eigen/src/Core/util/Memory.h), so a count of
// operator new alone would miss a matrix resized in a hot loop. Outside AddressSanitizer (which
// owns malloc) the count is therefore taken in malloc, calloc, realloc and the aligned forms,
// forwarding to glibc's own entry points; operator new reaches it through malloc.
#include "common/counting_allocator.h"

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <new>

namespace {
std::atomic<long> g_allocations{0};

#if defined(__SANITIZE_ADDRESS__)
constexpr bool kCountInNew = true;
#else
constexpr bool kCountInNew = false;
#endif

void* CountedAlloc(std::size_t size, std::size_t align) {
  if (kCountInNew) g_allocations.fetch_add(1, std::memory_order_relaxed);
  void* p = nullptr;
  if (align <= alignof(std::max_align_t)) {
    p = std::malloc(size == 0 ? 1 : size);
  } else if (posix_memalign(&p, align, size == 0 ? align : size) != 0) {
    p = nullptr;
  }
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
}  // namespace

#if !defined(__SANITIZE_ADDRESS__)
// glibc's allocator under its internal names (glibc exports them for exactly this use).
extern "C" {
void* __libc_malloc(std::size_t size);
void* __libc_calloc(std::size_t count, std::size_t size);
void* __libc_realloc(void* p, std::size_t size);
void* __libc_memalign(std::size_t align, std::size_t size);

void* malloc(std::size_t size) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_malloc(size);
}
void* calloc(std::size_t count, std::size_t size) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_calloc(count, size);
}
void* realloc(void* p, std::size_t size) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_realloc(p, size);
}
int posix_memalign(void** p, std::size_t align, std::size_t size) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  *p = __libc_memalign(align, size);
  return *p == nullptr ? ENOMEM : 0;
}
void* aligned_alloc(std::size_t align, std::size_t size) noexcept {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  return __libc_memalign(align, size);
}
}
#endif

namespace dynid::test_support {
long AllocationCount() { return g_allocations.load(std::memory_order_relaxed); }
}  // namespace dynid::test_support

void* operator new(std::size_t size) { return CountedAlloc(size, 0); }
void* operator new[](std::size_t size) { return CountedAlloc(size, 0); }
void* operator new(std::size_t size, std::align_val_t a) {
  return CountedAlloc(size, static_cast<std::size_t>(a));
}
void* operator new[](std::size_t size, std::align_val_t a) {
  return CountedAlloc(size, static_cast<std::size_t>(a));
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
