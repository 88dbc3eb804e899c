// trg: growth of big arrays on transparent huge pages (an internal helper of the core).
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <iterator>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace trg::detail {

/// Arrays from this size up are grown on huge pages.
constexpr std::size_t kHugePageMin = std::size_t{8} << 20;

#if defined(__linux__)
/// madvise(advice) on the whole `align`-byte pages inside [p, p + bytes), if there are any.
inline void advise_inside(const void* p, std::size_t bytes, std::uintptr_t align, int advice) {
  const std::uintptr_t begin = (reinterpret_cast<std::uintptr_t>(p) + align - 1) & ~(align - 1);
  const std::uintptr_t end = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(align - 1);
  if (end > begin) (void)madvise(reinterpret_cast<void*>(begin), end - begin, advice);
}
#endif

/// Asks the kernel to back the 2 MB-aligned part of [p, p + bytes) with transparent huge pages
/// (Linux madvise MADV_HUGEPAGE; elsewhere nothing). A hint: one fault per 2 MB instead of per
/// 4 kB, and fewer TLB misses, for arrays of hundreds of MB; the contents are unchanged and a
/// kernel that refuses it (THP "never") leaves everything as it was.
inline void advise_huge_pages(const void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  advise_inside(p, bytes, std::uintptr_t{2} << 20, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

/// Gives the whole 4 kB pages inside [p, p + bytes) back to the kernel (Linux madvise
/// MADV_DONTNEED; elsewhere nothing): for a part of a big array that is no longer read while
/// the array lives on. Reading them afterwards gives zeros; the caller must not.
inline void release_pages(const void* p, std::size_t bytes) {
#if defined(__linux__) && defined(MADV_DONTNEED)
  advise_inside(p, bytes, 4096, MADV_DONTNEED);
#else
  (void)p;
  (void)bytes;
#endif
}

/// Makes room in `v` for at least `n` elements, doubling as push_back would; a buffer of
/// kHugePageMin or more is advised onto huge pages before the elements are moved into it (so
/// that the move itself faults in huge pages).
template <class T>
void reserve_huge(std::vector<T>& v, std::size_t n) {
  if (n <= v.capacity()) return;
  const std::size_t cap = std::max(n, 2 * v.capacity());
  if (cap * sizeof(T) < kHugePageMin) {
    v.reserve(cap);
    return;
  }
  std::vector<T> next;
  next.reserve(cap);
  advise_huge_pages(next.data(), cap * sizeof(T));
  next.insert(next.end(), std::make_move_iterator(v.begin()), std::make_move_iterator(v.end()));
  v.swap(next);
}

/// `v` holding `n` copies of `value` (as assign), in a buffer advised onto huge pages when large.
template <class T>
void assign_huge(std::vector<T>& v, std::size_t n, const T& value) {
  if (n * sizeof(T) >= kHugePageMin && n > v.capacity()) {
    std::vector<T> next;
    next.reserve(n);
    advise_huge_pages(next.data(), n * sizeof(T));
    v.swap(next);
  }
  v.assign(n, value);
}

}  // namespace trg::detail
