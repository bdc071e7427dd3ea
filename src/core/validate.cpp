#include "naograsp/core/validate.hpp"

#include <cstdio>

#include "naograsp/core/error.hpp"

namespace naograsp {

std::string fmtNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void checkField(const std::string& source, const std::string& key, bool ok, double value, const std::string& rule) {
  if (ok) return;
  throw ConfigError(source + ": " + key + " = " + fmtNumber(value) + " (" + rule + ")");
}

}  // namespace naograsp
