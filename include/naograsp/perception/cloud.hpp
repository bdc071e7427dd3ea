#pragma once
/// \file Our one point-cloud value type: XYZ plus packed colour and an optional label, organized (an image
/// of width x height pixels, NaN where the sensor saw nothing) or unorganized (height 1). Struct of arrays,
/// so that the colour plane can be handed to OpenCV as a BGRA image without copying.

#include <cmath>
#include <cstdint>
#include <vector>

#include "naograsp/core/types.hpp"

namespace naograsp::perception {

/// One 3-D point (m), in whatever frame the cloud is in (camera optical frame for captures).
struct Xyz {
  float x = 0, y = 0, z = 0;
  /// True when all three coordinates are finite.
  bool finite() const { return std::isfinite(x) && std::isfinite(y) && std::isfinite(z); }
  /// As a double-precision vector.
  Vec3 vec() const { return Vec3(x, y, z); }
};

/// Packs 8-bit colour as PCL does: 0xAARRGGBB (in memory, little endian: B, G, R, A).
constexpr std::uint32_t packRgba(std::uint8_t r, std::uint8_t g, std::uint8_t b, std::uint8_t a = 255) {
  return (std::uint32_t(a) << 24) | (std::uint32_t(r) << 16) | (std::uint32_t(g) << 8) | std::uint32_t(b);
}
/// Red, green, blue channel of a packed colour.
constexpr std::uint8_t red(std::uint32_t c) { return (c >> 16) & 0xff; }
constexpr std::uint8_t green(std::uint32_t c) { return (c >> 8) & 0xff; }
constexpr std::uint8_t blue(std::uint32_t c) { return c & 0xff; }

/// A point cloud. Invariants: xyz.size() == width * height; rgba is empty or the same size (colour
/// present); label is empty or the same size (labels present).
struct Cloud {
  std::uint32_t width = 0;           ///< Points per row (all points when unorganized).
  std::uint32_t height = 1;          ///< Rows; 1 means unorganized.
  std::vector<Xyz> xyz;              ///< Coordinates (m); NaN for invalid pixels.
  std::vector<std::uint32_t> rgba;   ///< Packed colour 0xAARRGGBB, empty when the cloud has none.
  std::vector<std::uint32_t> label;  ///< Per-point label (PCD field `label`), empty when absent.
  /// PCD VIEWPOINT: sensor origin (m) and orientation quaternion (w x y z). Kept, never applied.
  double viewpoint[7] = {0, 0, 0, 1, 0, 0, 0};

  /// Number of points.
  std::size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  /// True for image-shaped clouds (height > 1).
  bool organized() const { return height > 1; }
  bool hasColor() const { return !rgba.empty(); }
  bool hasLabel() const { return !label.empty(); }
  /// Allocates `w x h` points, all NaN, with colour (black) if `color`.
  void resize(std::uint32_t w, std::uint32_t h, bool color, bool labels = false);
  /// Number of points with finite coordinates.
  std::size_t countFinite() const;
};

/// A new cloud holding the points `indices` of `in` (unorganized, colour and labels kept).
Cloud extractIndices(const Cloud& in, const std::vector<int>& indices);

}  // namespace naograsp::perception
