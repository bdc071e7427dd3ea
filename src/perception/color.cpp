// The HSV range and colour mode: parsing, checking and naming (color.hpp). OpenCV's stages are in color_cv.cpp.
#include <cerrno>
#include <cstdlib>
#include <sstream>
#include <utility>

#include "naograsp/core/validate.hpp"
#include "naograsp/perception/color.hpp"

namespace naograsp::perception {

namespace {
void failAt(const std::string& src, const std::string& key, double v, const std::string& rule) {
  checkField(src, key, false, v, rule);
}
}  // namespace

void checkHsvRange(const std::string& src, const std::string& key, const HsvRange& r) {
  // Each bad value is named with the value itself and its valid range.
  const std::pair<const char*, int> hues[] = {{"H1", r.h_lo}, {"H2", r.h_hi}};
  for (const auto& [name, v] : hues)
    if (v < 0 || v > 179) failAt(src, key + " hue " + name, v, "hues must be 0..179");
  if (r.s_lo < 0 || r.s_lo > 255) failAt(src, key + " saturation S1", r.s_lo, "must be 0..255");
  if (r.s_hi < 0 || r.s_hi > 255) failAt(src, key + " saturation S2", r.s_hi, "must be 0..255");
  if (r.s_lo > r.s_hi) failAt(src, key + " saturation S1", r.s_lo, "need S1 <= S2 = " + std::to_string(r.s_hi));
  if (r.v_lo < 0 || r.v_lo > 255) failAt(src, key + " value V1", r.v_lo, "must be 0..255");
  if (r.v_hi < 0 || r.v_hi > 255) failAt(src, key + " value V2", r.v_hi, "must be 0..255");
  if (r.v_lo > r.v_hi) failAt(src, key + " value V1", r.v_lo, "need V1 <= V2 = " + std::to_string(r.v_hi));
}

const char* toString(ColorMode m) { return enumName(m); }

ColorMode parseColorMode(const std::string& text, const std::string& what) { return parseEnum<ColorMode>(text, what); }

bool HsvRange::contains(int h, int s, int v) const {
  const bool hue = h_lo <= h_hi ? (h >= h_lo && h <= h_hi) : (h >= h_lo || h <= h_hi);
  return hue && s >= s_lo && s <= s_hi && v >= v_lo && v <= v_hi;
}

std::string HsvRange::toString() const {
  std::ostringstream s;
  s << h_lo << ':' << h_hi << ',' << s_lo << ':' << s_hi << ',' << v_lo << ':' << v_hi;
  return s.str();
}

HsvRange parseHsvRange(const std::string& text, const std::string& what) {
  // Six decimal integers H1:H2,S1:S2,V1:V2. Each is read whole (no silent wrap-around: 4294967295 is
  // refused as itself, not read as -1) and checked against its range with the text given echoed.
  static const char* const kNames[6] = {"hue H1", "hue H2", "saturation S1", "saturation S2", "value V1", "value V2"};
  static const char kSep[5] = {':', ',', ':', ',', ':'};
  const std::string shown = printableLine(text, 80);
  const std::string shape = what + ": '" + shown + "' is not H1:H2,S1:S2,V1:V2 (integers, OpenCV units)";
  int v[6];
  std::size_t pos = 0;
  for (int k = 0; k < 6; ++k) {
    const std::size_t b = pos;
    if (pos < text.size() && (text[pos] == '-' || text[pos] == '+')) ++pos;
    while (pos < text.size() && text[pos] >= '0' && text[pos] <= '9') ++pos;
    const std::string cell = text.substr(b, pos - b);
    if (cell.empty() || cell == "-" || cell == "+") throw ConfigError(shape);
    if (k < 5) {
      if (pos >= text.size() || text[pos] != kSep[k]) throw ConfigError(shape);
      ++pos;
    } else if (pos != text.size()) {
      throw ConfigError(shape);
    }
    const int hi = k < 2 ? 179 : 255;
    errno = 0;
    const long long x = std::strtoll(cell.c_str(), nullptr, 10);
    if (errno == ERANGE || x < 0 || x > hi)
      throw ConfigError(what + ": " + kNames[k] + " = " + printableLine(cell, 40) + " in '" + shown + "' (must be 0.." +
                        std::to_string(hi) + ")");
    v[k] = static_cast<int>(x);
  }
  HsvRange r{v[0], v[1], v[2], v[3], v[4], v[5]};
  checkHsvRange(what, "range", r);
  return r;
}

}  // namespace naograsp::perception
