// Large buffers filled once at load time: huge pages for them (header-only; nothing crosses
// the ABI).
#pragma once

#include <cstddef>
#include <cstdint>
#include <fstream>
#include <initializer_list>
#include <string>

#include <Eigen/Core>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace manitrack {

// A buffer just allocated (e.g. an Eigen matrix after resize) that nothing has written yet.
struct FreshBuffer {
  const void* data = nullptr;
  std::size_t bytes = 0;
};

template <class Derived>
FreshBuffer fresh_buffer(const Eigen::PlainObjectBase<Derived>& m) {
  return {m.data(), sizeof(typename Derived::Scalar) * static_cast<std::size_t>(m.size())};
}

// Smaller buffers are left alone: they live among other small blocks of the heap.
constexpr std::size_t kHugePageAdviceMinBytes = std::size_t(128) << 10;  // glibc's mmap threshold

// Asks Linux to back `buffers` with transparent huge pages before their first write; call it
// with all the buffers a load is about to fill, after allocating and before writing any. The
// contents are unchanged, only the page size. Advice, never an error: a no-op elsewhere than
// Linux, when transparent huge pages are 'never', or when the kernel refuses.
//
// Why: a fresh process has no memory to reuse, so every 4 KiB page a model load writes is a
// page fault, ~12 us a page on the development VM (~0.5 s for the ~130 MB of matrices a
// default bandai-10 model's load writes); a 2 MiB page costs ~0.1 ms. With THP in 'madvise'
// mode (the usual default) only advised memory gets huge pages. How:
//  1. MADV_HUGEPAGE on the 2 MiB-aligned span around each buffer. A 2 MiB page needs its
//     whole aligned region inside one advised mapping, and a buffer rarely starts or ends on
//     a 2 MiB boundary: glibc mmaps a large block as its own mapping, or (once a large block
//     was freed) carves it from the heap between smaller blocks. The span may include
//     neighbouring blocks or mappings; the advice changes only their page size, never their
//     contents, and where the span is partly unmapped the rest is still advised.
//  2. MADV_COLLAPSE (Linux >= 6.1) on the 2 MiB regions holding each buffer's first and last
//     byte: the allocator has already written its block header into the first, the
//     neighbouring block may be in the last, and a region with a 4 KiB page mapped gets only
//     4 KiB pages; collapsing copies those pages into one huge page.
inline void advise_huge_pages(const FreshBuffer* buffers, std::size_t count) noexcept {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  static const bool allowed = []() noexcept {
    try {
      std::ifstream in("/sys/kernel/mm/transparent_hugepage/enabled");
      std::string modes;
      return std::getline(in, modes) && modes.find("[never]") == std::string::npos;
    } catch (...) {
      return false;
    }
  }();
  if (!allowed) return;
  constexpr std::uintptr_t kHuge = std::uintptr_t(2) << 20;
  constexpr int kCollapse = 25;  // MADV_COLLAPSE (uapi value; older C headers lack the name)
  const auto advised = [](const FreshBuffer& b) { return b.data != nullptr && b.bytes >= kHugePageAdviceMinBytes; };
  const auto head = [](const FreshBuffer& b) { return reinterpret_cast<std::uintptr_t>(b.data) & ~(kHuge - 1); };
  const auto tail = [](const FreshBuffer& b) {
    return (reinterpret_cast<std::uintptr_t>(b.data) + b.bytes - 1) & ~(kHuge - 1);
  };
  for (std::size_t i = 0; i < count; ++i) {
    if (!advised(buffers[i])) continue;
    const std::uintptr_t begin = head(buffers[i]), end = tail(buffers[i]) + kHuge;
    (void)::madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
  }
  for (std::size_t i = 0; i < count; ++i) {
    if (!advised(buffers[i])) continue;
    // Fails (ignored) unless the region is inside one eligible mapping.
    (void)::madvise(reinterpret_cast<void*>(head(buffers[i])), kHuge, kCollapse);
    if (tail(buffers[i]) != head(buffers[i])) (void)::madvise(reinterpret_cast<void*>(tail(buffers[i])), kHuge, kCollapse);
  }
#else
  (void)buffers;
  (void)count;
#endif
}

inline void advise_huge_pages(std::initializer_list<FreshBuffer> buffers) noexcept {
  advise_huge_pages(buffers.begin(), buffers.size());
}

}  // namespace manitrack
