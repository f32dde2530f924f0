#pragma once
/// A fixed-size, zero-initialised array of trivially copyable values for the simulator's
/// per-sensor-pixel state (tens of MB, touched at random blocks every render). It is aligned
/// to the 2 MiB huge page size and asks the kernel for transparent huge pages, so a visit to a
/// random block costs a cache miss but rarely a TLB miss as well.

#include <sys/mman.h>

#include <algorithm>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <type_traits>

namespace evtr::sim {

template <typename T>
class PageBuffer {
  static_assert(std::is_trivially_copyable_v<T>);

 public:
  PageBuffer() = default;
  /// n values, all bytes zero. Throws std::bad_alloc when memory is exhausted.
  explicit PageBuffer(std::size_t n) : n_(n) {
    constexpr std::size_t kHuge = std::size_t{2} << 20;
    const std::size_t bytes = n * sizeof(T);
    const std::size_t align = bytes >= kHuge ? kHuge : 64;
    const std::size_t rounded = std::max(align, (bytes + align - 1) / align * align);  // aligned_alloc needs a multiple
    void* p = std::aligned_alloc(align, rounded);
    if (p == nullptr) throw std::bad_alloc();
    if (align == kHuge) (void)madvise(p, rounded, MADV_HUGEPAGE);  // a hint: without it, the same values, slower
    std::memset(p, 0, rounded);
    data_.reset(static_cast<T*>(p));
  }
  T* data() noexcept { return data_.get(); }
  const T* data() const noexcept { return data_.get(); }
  T& operator[](std::size_t i) noexcept { return data_.get()[i]; }
  const T& operator[](std::size_t i) const noexcept { return data_.get()[i]; }
  std::size_t size() const noexcept { return n_; }

 private:
  struct Free {
    void operator()(T* p) const noexcept { std::free(p); }
  };
  std::unique_ptr<T, Free> data_;
  std::size_t n_ = 0;
};

}  // namespace evtr::sim
