// Large numerical buffers (factors, per-vertex tables, solve scratch) on transparent huge pages.
//
// Why: on the deployment VM, touching fresh memory costs ~4.8 ms per MB with 4 KiB pages (a
// hypervisor trap per page fault), which alone would be ~3 s for an ARAP session on a
// 692k-vertex mesh. madvise(MADV_HUGEPAGE) plus MADV_POPULATE_WRITE (fault the whole range in
// one call) brings that to ~0.35 ms per MB (256 MB in 87 ms instead of 1230 ms). Both
// are hints: where the kernel refuses them the buffer is still correct, only slower to touch.
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace deform {

/// Buffers at least this large get their own huge-page mapping; smaller ones use malloc.
inline constexpr std::size_t kHugeBufferMinBytes = std::size_t{1} << 21;

/// Zero-filled memory for `bytes` bytes, aligned to 64 bytes. Throws std::bad_alloc.
void* allocate_large(std::size_t bytes);
/// Releases memory from allocate_large (the same size must be passed).
void free_large(void* p, std::size_t bytes) noexcept;

/// std::allocator replacement that puts large arrays on huge pages.
template <class T>
struct LargeAllocator {
  using value_type = T;
  LargeAllocator() = default;
  template <class U>
  LargeAllocator(const LargeAllocator<U>&) noexcept {}  // NOLINT(google-explicit-constructor)
  T* allocate(std::size_t n) { return static_cast<T*>(allocate_large(n * sizeof(T))); }
  void deallocate(T* p, std::size_t n) noexcept { free_large(p, n * sizeof(T)); }
  template <class U>
  bool operator==(const LargeAllocator<U>&) const noexcept {
    return true;
  }
};

/// A std::vector whose storage is huge-page backed when large.
template <class T>
using LargeVector = std::vector<T, LargeAllocator<T>>;

}  // namespace deform
