#include "naograsp/core/memory.hpp"

// <cstdlib> defines __GLIBC__ (through <features.h>) on glibc systems; without a standard header first the
// test below was always false and keepFreedMemory() compiled to nothing.
#include <cstdlib>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

namespace naograsp {

void keepFreedMemory() {
#if defined(__GLIBC__)
  mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 64 << 20);
#endif
}

}  // namespace naograsp
