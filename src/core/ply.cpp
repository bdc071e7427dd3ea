#include "naograsp/core/ply.hpp"

#include <cstring>
#include <sstream>
#include <stdexcept>

namespace naograsp {

std::string encodePly(const PlyCloud& c, PlyFormat format) {
  const bool colour = !c.colours.empty();
  if (colour && c.colours.size() != c.points.size())
    throw std::invalid_argument("encodePly: " + std::to_string(c.colours.size()) + " colours for " +
                                std::to_string(c.points.size()) + " points");
  for (const auto& [a, b] : c.edges)
    if (a >= c.points.size() || b >= c.points.size()) throw std::invalid_argument("encodePly: edge to a missing point");
  std::ostringstream s;
  s.precision(7);
  s << "ply\nformat " << (format == PlyFormat::kAscii ? "ascii" : "binary_little_endian") << " 1.0\n";
  if (!c.comment.empty()) s << "comment " << c.comment << "\n";
  s << "element vertex " << c.points.size() << "\nproperty float x\nproperty float y\nproperty float z\n";
  if (colour) s << "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  if (!c.edges.empty()) s << "element edge " << c.edges.size() << "\nproperty int vertex1\nproperty int vertex2\n";
  s << "end_header\n";
  if (format == PlyFormat::kAscii) {
    for (std::size_t i = 0; i < c.points.size(); ++i) {
      const Vec3& p = c.points[i];
      s << p.x() << " " << p.y() << " " << p.z();
      if (colour) s << " " << int(c.colours[i][0]) << " " << int(c.colours[i][1]) << " " << int(c.colours[i][2]);
      s << "\n";
    }
    for (const auto& [a, b] : c.edges) s << a << " " << b << "\n";
    return s.str();
  }
  std::string out = s.str();
  const std::size_t header = out.size(), per = 12 + (colour ? 3 : 0);
  out.resize(header + c.points.size() * per + c.edges.size() * 8);
  char* dst = &out[header];
  for (std::size_t i = 0; i < c.points.size(); ++i) {  // x86-64 and ARM64 are little-endian
    const float v[3] = {static_cast<float>(c.points[i].x()), static_cast<float>(c.points[i].y()),
                        static_cast<float>(c.points[i].z())};
    std::memcpy(dst, v, 12);
    dst += 12;
    if (colour) {
      std::memcpy(dst, c.colours[i].data(), 3);
      dst += 3;
    }
  }
  for (const auto& [a, b] : c.edges) {
    const std::int32_t e[2] = {static_cast<std::int32_t>(a), static_cast<std::int32_t>(b)};
    std::memcpy(dst, e, 8);
    dst += 8;
  }
  return out;
}

}  // namespace naograsp
