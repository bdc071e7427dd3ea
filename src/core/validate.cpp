#include "naograsp/core/validate.hpp"

#include <algorithm>
#include <cstdio>

#include "naograsp/core/error.hpp"

namespace naograsp {

std::string fmtNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string printableLine(const std::string& text, std::size_t max_bytes) {
  std::string out;
  out.reserve(std::min(text.size(), max_bytes) + 16);
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  std::size_t i = 0;
  auto escape = [&](unsigned char c) {
    char b[8];
    std::snprintf(b, sizeof b, "\\x%02X", c);
    out += b;
  };
  while (i < n) {
    if (out.size() >= max_bytes) {
      out += "... (" + std::to_string(n - i) + " more bytes)";
      break;
    }
    const unsigned char c = s[i];
    if (c >= 0x20 && c < 0x7F) {
      out += static_cast<char>(c);
      ++i;
      continue;
    }
    // A complete, minimal UTF-8 sequence of 2..4 bytes is kept as it is.
    int len = c >= 0xC2 && c <= 0xDF ? 2 : c >= 0xE0 && c <= 0xEF ? 3 : c >= 0xF0 && c <= 0xF4 ? 4 : 0;
    bool ok = len > 0 && i + len <= n;
    for (int k = 1; ok && k < len; ++k) ok = (s[i + k] & 0xC0) == 0x80;
    if (ok && len == 3 && ((c == 0xE0 && s[i + 1] < 0xA0) || (c == 0xED && s[i + 1] >= 0xA0))) ok = false;
    if (ok && len == 4 && ((c == 0xF0 && s[i + 1] < 0x90) || (c == 0xF4 && s[i + 1] >= 0x90))) ok = false;
    if (ok) {
      out.append(text, i, static_cast<std::size_t>(len));
      i += static_cast<std::size_t>(len);
    } else {
      escape(c);
      ++i;
    }
  }
  return out;
}

void checkField(const std::string& source, const std::string& key, bool ok, double value, const std::string& rule) {
  if (ok) return;
  throw ConfigError(source + ": " + key + " = " + fmtNumber(value) + " (" + rule + ")");
}

}  // namespace naograsp
