#include "naograsp/core/validate.hpp"

#include "naograsp/core/enum_names.hpp"
#include "naograsp/core/error.hpp"

#include <cctype>

#include <algorithm>
#include <cstdio>

#include "naograsp/core/error.hpp"

namespace naograsp {

std::string fmtNumber(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

namespace {

// Length of the complete, minimal UTF-8 sequence of 2..4 bytes at s[i], or 0.
int utf8Length(const unsigned char* s, std::size_t i, std::size_t n) {
  const unsigned char c = s[i];
  const int len = c >= 0xC2 && c <= 0xDF ? 2 : c >= 0xE0 && c <= 0xEF ? 3 : c >= 0xF0 && c <= 0xF4 ? 4 : 0;
  bool ok = len > 0 && i + std::size_t(len) <= n;
  for (int k = 1; ok && k < len; ++k) ok = (s[i + std::size_t(k)] & 0xC0) == 0x80;
  if (ok && len == 3 && ((c == 0xE0 && s[i + 1] < 0xA0) || (c == 0xED && s[i + 1] >= 0xA0))) ok = false;
  if (ok && len == 4 && ((c == 0xF0 && s[i + 1] < 0x90) || (c == 0xF4 && s[i + 1] >= 0x90))) ok = false;
  return ok ? len : 0;
}

void escapeByte(std::string& out, unsigned char c) {
  char b[8];
  std::snprintf(b, sizeof b, "\\x%02X", c);
  out += b;
}

}  // namespace

std::string printableLine(const std::string& text, std::size_t max_bytes) {
  std::string out;
  out.reserve(std::min(text.size(), max_bytes) + 16);
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  std::size_t i = 0;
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
    const int len = utf8Length(s, i, n);
    if (len) {
      out.append(text, i, static_cast<std::size_t>(len));
      i += static_cast<std::size_t>(len);
    } else {
      escapeByte(out, c);
      ++i;
    }
  }
  return out;
}

std::string validUtf8(const std::string& text) {
  const auto* s = reinterpret_cast<const unsigned char*>(text.data());
  const std::size_t n = text.size();
  std::size_t i = 0;
  while (i < n && s[i] < 0x80) ++i;
  if (i == n) return text;  // the common case: ASCII
  std::string out(text, 0, i);
  while (i < n) {
    const unsigned char c = s[i];
    if (c < 0x80) {
      out += static_cast<char>(c), ++i;
    } else if (const int len = utf8Length(s, i, n)) {
      out.append(text, i, static_cast<std::size_t>(len)), i += static_cast<std::size_t>(len);
    } else {
      escapeByte(out, c), ++i;
    }
  }
  return out;
}

std::string safeFileName(const std::string& name) {
  std::string out;
  const auto* s = reinterpret_cast<const unsigned char*>(name.data());
  const std::size_t n = name.size();
  for (std::size_t i = 0; i < n;) {
    const unsigned char c = s[i];
    if (c >= 0x80) {
      const int len = utf8Length(s, i, n);
      if (len) {
        out.append(name, i, std::size_t(len)), i += std::size_t(len);
      } else {
        out += '_', ++i;
      }
      continue;
    }
    out += (c < 0x20 || c == 0x7F || c == '/' || c == '\\') ? '_' : char(c);
    ++i;
  }
  if (out.empty() || out[0] == '.') out = "_" + out;  // never "", ".", ".." or a hidden name
  if (out.size() > 120) {  // cut at a character boundary
    std::size_t cut = 120;
    while (cut > 0 && (static_cast<unsigned char>(out[cut]) & 0xC0) == 0x80) --cut;
    out.resize(cut);
  }
  return out;
}

void checkField(const std::string& source, const std::string& key, bool ok, double value, const std::string& rule) {
  if (ok) return;
  throw ConfigError(source + ": " + key + " = " + fmtNumber(value) + " (" + rule + ")");
}

void throwBadName(const std::string& what, const std::string& text, const std::string& choices) {
  throw ConfigError(what + " = '" + printableLine(text, 80) + "' (must be " + choices + ")");
}

}  // namespace naograsp
