#pragma once
// Storage for large host buffers (tensors read from files, the CPU path's weights and
// activations) on transparent huge pages where the kernel offers them (THP "madvise" mode,
// Debian's default): a 2 MiB page takes one fault and one TLB entry where 4 KiB pages take 512.
// That made a released-size CPU window ~6 % faster, and reading a 2.8 GB weight file, whose
// time went to page faults, several times faster (the same effect as
// GLIBC_TUNABLES=glibc.malloc.hugetlb=1, without asking the user to set it). Small buffers go
// to the ordinary heap.
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>
#include <vector>

#include <sys/mman.h>

namespace haptic {

template <class T>
struct HugePageAllocator {
  using value_type = T;
  static constexpr size_t kPage = size_t{2} << 20;
  static constexpr size_t kMinBytes = size_t{4} << 20;  // below this, padding would cost more

  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) {}

  T* allocate(size_t n) {
    const size_t bytes = n * sizeof(T);
    if (bytes < kMinBytes) {
      if (void* p = std::malloc(bytes ? bytes : 1)) return static_cast<T*>(p);
      throw std::bad_alloc();
    }
    // Before anything touches the memory, so the first faults already come as huge pages.
    const size_t rounded = (bytes + kPage - 1) / kPage * kPage;
    void* p = std::aligned_alloc(kPage, rounded);
    if (!p) throw std::bad_alloc();
    ::madvise(p, rounded, MADV_HUGEPAGE);  // advice only: ignored where THP is off
    return static_cast<T*>(p);
  }
  void deallocate(T* p, size_t) { std::free(p); }

  template <class U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }
};

using FloatBuffer = std::vector<float, HugePageAllocator<float>>;
using ByteBuffer = std::vector<uint8_t, HugePageAllocator<uint8_t>>;

}  // namespace haptic
