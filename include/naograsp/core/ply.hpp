#pragma once
/// \file The one PLY writer (points with optional colours and edges), read by MeshLab, Open3D, CloudCompare
/// and PCL: ASCII (7 significant digits, for small scenes a user may read) or binary little-endian (float
/// coordinates, uchar colours, int edges, for large clouds).

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "naograsp/core/types.hpp"

namespace naograsp {

/// What a PLY file holds: points, a colour per point (or none), edges between points (or none).
struct PlyCloud {
  std::string comment;                                  ///< One header comment line (printable, no newline).
  std::vector<Vec3> points;
  std::vector<std::array<std::uint8_t, 3>> colours;     ///< Empty, or one per point (red, green, blue).
  std::vector<std::pair<std::size_t, std::size_t>> edges;  ///< Point index pairs.

  /// Appends a coloured point and returns its index.
  std::size_t add(const Vec3& p, std::uint8_t red, std::uint8_t green, std::uint8_t blue) {
    points.push_back(p);
    colours.push_back({red, green, blue});
    return points.size() - 1;
  }
};

enum class PlyFormat { kAscii, kBinary };

/// The file's bytes. Throws std::invalid_argument when colours are neither empty nor one per point, or an
/// edge names a point that does not exist.
std::string encodePly(const PlyCloud& cloud, PlyFormat format);

}  // namespace naograsp
