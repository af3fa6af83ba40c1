// Private to core/mesh: union-find over vertex (or corner) ids and the scratch array it lives
// in, shared by the mesh checks (validate.cpp) and the connected components (components.cpp).
#pragma once

#include <sys/mman.h>

#include <cstddef>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>

namespace deform::detail {

/// An uninitialized array of trivially copyable T for large scratch data. Big arrays come from
/// an anonymous mapping with a huge-page hint: on a 1.4M-face mesh the scratch memory is ~80 MB,
/// and faulting it in 4 KB pages costs more than the validation itself.
template <class T>
class ScratchArray {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  explicit ScratchArray(std::size_t n) : n_(n) {
    const std::size_t bytes = n * sizeof(T);
    if (bytes >= kMapThreshold) {
      mapped_ = (bytes + kHuge - 1) & ~(kHuge - 1);
      void* p =
          ::mmap(nullptr, mapped_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
      if (p != MAP_FAILED) {
#ifdef MADV_HUGEPAGE
        ::madvise(p, mapped_, MADV_HUGEPAGE);  // a hint; failure is harmless
#endif
        data_ = static_cast<T*>(p);
        return;
      }
      mapped_ = 0;
    }
    heap_.reset(new T[n ? n : 1]);  // throws std::bad_alloc like any allocation
    data_ = heap_.get();
  }
  ScratchArray(const ScratchArray&) = delete;
  ScratchArray& operator=(const ScratchArray&) = delete;
  ~ScratchArray() {
    if (mapped_) ::munmap(data_, mapped_);
  }
  T* data() {
    return data_;
  }
  T& operator[](std::size_t i) {
    return data_[i];
  }
  std::size_t size() const {
    return n_;
  }

 private:
  static constexpr std::size_t kHuge = std::size_t{2} << 20;
  static constexpr std::size_t kMapThreshold = std::size_t{4} << 20;
  std::size_t n_;
  std::size_t mapped_ = 0;
  std::unique_ptr<T[]> heap_;
  T* data_ = nullptr;
};

/// Union-find with path halving; roots are the smallest id of their set (so a scan in id order
/// meets every set's root first).
class DisjointSets {
 public:
  explicit DisjointSets(std::size_t n) : parent_(n) {
    for (std::size_t i = 0; i < n; ++i) parent_[i] = static_cast<int>(i);
  }
  int find(int x) {
    while (parent_[x] != x) {
      parent_[x] = parent_[parent_[x]];
      x = parent_[x];
    }
    return x;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a == b) return;
    if (a < b) std::swap(a, b);
    parent_[a] = b;
  }

 private:
  ScratchArray<int> parent_;
};

}  // namespace deform::detail
