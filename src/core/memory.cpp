#include "naograsp/core/memory.hpp"

// <cstdlib> defines __GLIBC__ (through <features.h>) on glibc systems; without a standard header first the
// test below was always false and keepFreedMemory() compiled to nothing.
#include <cstdlib>
#if defined(__GLIBC__)
#include <malloc.h>
#endif
#if defined(__linux__)
#include <sys/mman.h>
#endif

#include <cstdint>
#include <new>

namespace naograsp {

void keepFreedMemory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
#endif
}

#if defined(__linux__)
namespace {
// madvise on the part of [p, p + bytes) that lies on whole `align`-sized blocks (nothing if there is none).
void adviseInside(void* p, std::size_t bytes, std::uintptr_t align, int advice) noexcept {
  const std::uintptr_t begin = (reinterpret_cast<std::uintptr_t>(p) + align - 1) & ~(align - 1);
  const std::uintptr_t end = (reinterpret_cast<std::uintptr_t>(p) + bytes) & ~(align - 1);
  if (end > begin) (void)madvise(reinterpret_cast<void*>(begin), end - begin, advice);
}
}  // namespace
#endif

void prepareForFirstWrite(void* p, std::size_t bytes) noexcept {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  adviseInside(p, bytes, std::uintptr_t(2) << 20, MADV_HUGEPAGE);
#endif
#if defined(__linux__) && defined(MADV_POPULATE_WRITE)
  // And every page of it mapped in one call rather than one fault per page (Linux 5.14+; older kernels
  // refuse the advice, and the pages fault in as before).
  adviseInside(p, bytes, 4096, MADV_POPULATE_WRITE);
#endif
  (void)p;
  (void)bytes;
}

void* allocateLarge(std::size_t bytes) {
  constexpr std::size_t kLarge = std::size_t(1) << 20, kHuge = std::size_t(2) << 20;
  if (bytes < kLarge) {
    void* p = std::malloc(bytes ? bytes : 1);
    if (!p) throw std::bad_alloc();
    return p;
  }
  const std::size_t rounded = (bytes + kHuge - 1) / kHuge * kHuge;
  void* p = nullptr;
  if (posix_memalign(&p, kHuge, rounded) != 0 || !p) throw std::bad_alloc();
  prepareForFirstWrite(p, rounded);  // advice only (huge pages, mapped in one call): the memory is the same
  return p;
}

void freeLarge(void* p) noexcept { std::free(p); }

}  // namespace naograsp
