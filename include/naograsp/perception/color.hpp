#pragma once
/// \file HSV colour segmentation (paper section II.E): the range, explicit or read off the H-S histogram, the
/// points of that colour, and the organized mask's median filter and morphology. OpenCV stays inside the
/// implementation.

#include <cstdint>
#include <string>
#include <vector>

#include "naograsp/core/error.hpp"
#include "naograsp/core/enum_names.hpp"
#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// An HSV box in OpenCV units (H 0..179, S and V 0..255). When h_lo > h_hi the hue range wraps through 0
/// (red: 170:10).
struct HsvRange {
  int h_lo = 0, h_hi = 10, s_lo = 100, s_hi = 255, v_lo = 50, v_hi = 255;
  /// True if (h, s, v) lies inside (hue wrap-around honoured).
  bool contains(int h, int s, int v) const;
  /// "H1:H2,S1:S2,V1:V2".
  std::string toString() const;
};
/// Parses "H1:H2,S1:S2,V1:V2" (OpenCV units). Throws ConfigError "<what>: ..." naming the bad part.
HsvRange parseHsvRange(const std::string& text, const std::string& what);
/// Checks a range's six values and their order; throws ConfigError "<source>: <key> ..." naming the first bad one.
void checkHsvRange(const std::string& source, const std::string& key, const HsvRange& r);

/// How the target's colour is chosen.
enum class ColorMode {
  kAuto,   ///< The H-S histogram peak.
  kRange,  ///< ColorParams::range.
  kNone,   ///< No colour: the above-plane clusters are the candidates.
};
inline constexpr EnumName<ColorMode> kColorModeNames[] = {{ColorMode::kAuto, "auto"}, {ColorMode::kRange, "range"}, {ColorMode::kNone, "none"}};
constexpr const auto& enumNames(ColorMode) { return kColorModeNames; }
/// "auto", "range", "none".
const char* toString(ColorMode m);
/// Parses auto | range | none. Throws ConfigError "<what> = '<text>' (must be auto, range or none)".
ColorMode parseColorMode(const std::string& text, const std::string& what);

/// HSV colour segmentation.
struct ColorParams {
  ColorMode mode = ColorMode::kAuto;  ///< How the colour is chosen.
  HsvRange range;                     ///< Used in ColorMode::kRange.
  int min_saturation = 90;    ///< Auto: only points at least this saturated vote ...
  int min_value = 40;         ///< ... and at least this bright.
  int hue_bin = 6;            ///< Auto: histogram bin width in hue (OpenCV units).
  int sat_bin = 32;           ///< Auto: histogram bin width in saturation.
  int hue_halfwidth = 10;     ///< Auto: chosen range is peak hue +- this.
};
/// Median filter and morphological opening then closing of the colour mask (organized only).
struct MaskParams {
  int median_ksize = 5;  ///< Odd; 1 disables.
  int open_ksize = 3;    ///< Elliptic kernel; 1 disables.
  int close_ksize = 7;   ///< Elliptic kernel; 1 disables.
};

/// HSV (OpenCV 8-bit units, 3 bytes per point) of the points `idx`, via cv::cvtColor on the bounding
/// rectangle of `idx` (organized) or on a strip of the points (unorganized). Requires colour.
std::vector<std::uint8_t> hsvOfPoints(const Cloud& cloud, const std::vector<int>& idx);
/// Limits OpenCV's worker threads (the benchmark measures one core); n <= 0 restores OpenCV's default.
void setImageThreads(int n);
/// Stage 7a: the HSV range from the H-S histogram peak of the saturated points of `idx` (paper: the
/// threshold is read off the histogram). Fails without colour or without saturated points.
/// `hsv`, if given, is hsvOfPoints(cloud, idx) computed once by the caller.
Result<HsvRange> chooseHsvRange(const Cloud& cloud, const std::vector<int>& idx, const ColorParams& p,
                                const std::vector<std::uint8_t>* hsv = nullptr);
/// Stage 7b: the points of `idx` whose colour lies in `range` (OpenCV's HSV conversion). For organized
/// clouds `mask` (width x height, 0/255) is filled too.
std::vector<int> segmentColor(const Cloud& cloud, const std::vector<int>& idx, const HsvRange& range,
                              std::vector<std::uint8_t>* mask = nullptr, const std::vector<std::uint8_t>* hsv = nullptr);
/// Stage 8: median filter, opening, closing of an organized mask; the result is ANDed with `allowed`
/// (points that may belong to the target) and returned as indices.
std::vector<int> filterMask(const Cloud& cloud, std::vector<std::uint8_t>& mask,
                            const std::vector<int>& allowed, const MaskParams& p);

}  // namespace naograsp::perception
