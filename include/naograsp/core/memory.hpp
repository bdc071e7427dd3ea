#pragma once
/// \file Heap behaviour: for programs that time contenders one after another, and for big buffers filled once.

#include <cstddef>
#include <new>

namespace naograsp {

/// Tells glibc's malloc to keep freed memory instead of returning it to the system, so that whichever
/// contender runs after a big run does not pay page faults for fresh pages (enough to triple a short
/// planner's time in planning_bench). A no-op elsewhere.
void keepFreedMemory();

/// Prepares a big buffer before its first write (Linux): the kernel is advised to back its 2 MiB-aligned part
/// with huge pages (transparent huge pages in "madvise" mode), and its pages are mapped in one call
/// (MADV_POPULATE_WRITE, Linux 5.14+) instead of one fault per 4 KiB page (on a VM, faults can be a large
/// share of loading a capture: perception_bench's load figures). Advice only: the memory and
/// its contents are the same either way, and kernels without the advice fault the pages in as before.
void prepareForFirstWrite(void* p, std::size_t bytes) noexcept;

/// Memory for large arrays that are filled once and then only read (the field): blocks of 1 MiB and more
/// are 2 MiB-aligned and marked for transparent huge pages where Linux offers them, so that a field of a
/// few megabytes costs a handful of page faults instead of one per 4 KiB page (without, the faults were most
/// of building a field: mapping_bench). Elsewhere, or below 1 MiB, plain heap memory.
void* allocateLarge(std::size_t bytes);
/// Frees what allocateLarge returned.
void freeLarge(void* p) noexcept;
/// std::allocator-compatible wrapper of allocateLarge / freeLarge.
template <typename T>
struct LargeAllocator {
  using value_type = T;
  LargeAllocator() = default;
  template <typename U>
  LargeAllocator(const LargeAllocator<U>&) noexcept {}
  T* allocate(std::size_t n) { return static_cast<T*>(allocateLarge(n * sizeof(T))); }
  void deallocate(T* p, std::size_t) noexcept { freeLarge(p); }
  template <typename U>
  bool operator==(const LargeAllocator<U>&) const noexcept { return true; }
  template <typename U>
  bool operator!=(const LargeAllocator<U>&) const noexcept { return false; }
};

}  // namespace naograsp
