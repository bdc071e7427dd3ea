#pragma once
// Squared distances between points, in double and in float (the inner loops' precision).
#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception::detail {

inline double dist2(const Xyz& a, const Xyz& b) {
  const double dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

inline float dist2f(const Xyz& a, const Xyz& b) {
  const float dx = a.x - b.x, dy = a.y - b.y, dz = a.z - b.z;
  return dx * dx + dy * dy + dz * dz;
}

}  // namespace naograsp::perception::detail
