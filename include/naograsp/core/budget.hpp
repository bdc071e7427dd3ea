#pragma once
/// \file The memory budget: work whose size follows from the input (a cloud a header declares, a map's
/// voxel count, a benchmark's runs) is estimated before it starts and refused above the budget, with a
/// message naming the input, instead of running out of memory minutes later.

#include <cstdint>
#include <string>

namespace naograsp {

/// The positive integer in environment variable `name`, or `fallback` when it is unset or not one.
std::uint64_t envBytes(const char* name, std::uint64_t fallback);

/// Bytes one run may plan to hold: NAOGRASP_MAX_MEMORY_BYTES if set to a positive integer, else 2 GiB
/// (a VGA capture needs ~10 MB, the bundled map ~50 MB).
std::uint64_t memoryBudgetBytes();

/// Throws ConfigError "<what> needs about N MB, above the memory budget of M MB (set
/// NAOGRASP_MAX_MEMORY_BYTES to allow more)" when `bytes` exceeds memoryBudgetBytes().
void checkMemoryBudget(const std::string& what, double bytes);

}  // namespace naograsp
