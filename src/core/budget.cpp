#include "naograsp/core/budget.hpp"

#include <cerrno>
#include <cstdlib>

#include "naograsp/core/error.hpp"
#include "naograsp/core/validate.hpp"

namespace naograsp {

std::uint64_t envBytes(const char* name, std::uint64_t fallback) {
  const char* env = std::getenv(name);
  if (env && *env) {
    char* end = nullptr;
    errno = 0;
    const unsigned long long v = std::strtoull(env, &end, 10);
    if (errno == 0 && end && *end == '\0' && v > 0) return std::uint64_t(v);
  }
  return fallback;
}

std::uint64_t memoryBudgetBytes() { return envBytes("NAOGRASP_MAX_MEMORY_BYTES", std::uint64_t(2) << 30); }

void checkMemoryBudget(const std::string& what, double bytes) {
  const double budget = double(memoryBudgetBytes());
  if (!(bytes <= budget))  // NaN too
    throw ConfigError(what + " needs about " + fmtNumber(bytes / 1048576.0) + " MB, above the memory budget of " +
                      fmtNumber(budget / 1048576.0) + " MB (set NAOGRASP_MAX_MEMORY_BYTES to allow more)");
}

}  // namespace naograsp
