#pragma once
/// \file Simple solids used by the collision models (all in the torso frame, metres): spheres, capsules,
/// oriented boxes and half-spaces, with the exact point/sphere tests the fast checker needs. Inline because
/// they sit in the innermost loops of the state checks.

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

#include "naograsp/core/types.hpp"

namespace naograsp::mapping {

/// A sphere: centre (m, torso frame) and radius (m).
struct Sphere {
  Vec3 center = Vec3::Zero();
  double radius = 0.0;
};

/// A capsule: the set of points within `radius` of the segment a-b (torso frame, m).
struct Capsule {
  Vec3 a = Vec3::Zero();
  Vec3 b = Vec3::Zero();
  double radius = 0.0;
};

/// An oriented box: `T_torso_box` places the box frame, whose origin is the box centre; `half_extents` are
/// the half side lengths along the box axes (m).
struct Box {
  Pose T_torso_box = Pose::Identity();
  Vec3 half_extents = Vec3::Zero();
};
/// The 8 corners of `box` (torso frame); corner k has +x when bit 0 is set, +y bit 1, +z bit 2.
inline std::array<Vec3, 8> boxCorners(const Box& box) {
  std::array<Vec3, 8> c;
  for (int k = 0; k < 8; ++k) {
    const Vec3 sgn((k & 1) ? 1 : -1, (k & 2) ? 1 : -1, (k & 4) ? 1 : -1);
    c[std::size_t(k)] = box.T_torso_box * Vec3(sgn.cwiseProduct(box.half_extents));
  }
  return c;
}

/// A half-space {p : normal . p <= offset} (normal of unit length, pointing out of the solid), e.g. a table
/// top at height h with everything below it solid: normal (0, 0, 1), offset h.
struct HalfSpace {
  Vec3 normal = Vec3::UnitZ();
  double offset = 0.0;
};

/// Distance from `p` to the segment a-b (m).
inline double distancePointSegment(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  double t = len2 > 0.0 ? (p - a).dot(ab) / len2 : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (p - (a + t * ab)).norm();
}

/// Distance from `p` to the box's solid (0 inside) (m).
inline double distancePointBox(const Vec3& p, const Box& box) {
  // R^T (p - t): the box frame's coordinates without forming the inverse transform (hot in the fast checker).
  const Vec3 local = box.T_torso_box.linear().transpose() * (p - box.T_torso_box.translation());
  const Vec3 excess = (local.cwiseAbs() - box.half_extents).cwiseMax(0.0);
  return excess.norm();
}

/// Separating-axis test of two oriented boxes: the smallest overlap of their projections over the 15 axes
/// (the 3 + 3 face normals and the 9 edge cross products, m). Negative: they are apart (some axis separates
/// them); positive: they overlap, and the figure is the depth along the axis of least overlap (exact for a
/// face against a face, an upper bound on the penetration depth otherwise).
inline double boxOverlap(const Box& a, const Box& b) {
  const Mat3 A = a.T_torso_box.linear(), B = b.T_torso_box.linear();
  const Vec3 t = b.T_torso_box.translation() - a.T_torso_box.translation();
  double least = std::numeric_limits<double>::infinity();
  auto axis = [&](const Vec3& l) {
    const double ra = a.half_extents.x() * std::abs(A.col(0).dot(l)) + a.half_extents.y() * std::abs(A.col(1).dot(l)) +
                      a.half_extents.z() * std::abs(A.col(2).dot(l));
    const double rb = b.half_extents.x() * std::abs(B.col(0).dot(l)) + b.half_extents.y() * std::abs(B.col(1).dot(l)) +
                      b.half_extents.z() * std::abs(B.col(2).dot(l));
    least = std::min(least, ra + rb - std::abs(t.dot(l)));
  };
  for (int i = 0; i < 3; ++i) axis(A.col(i));
  for (int i = 0; i < 3; ++i) axis(B.col(i));
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const Vec3 l = A.col(i).cross(B.col(j));
      const double n = l.norm();
      if (n > 1e-9) axis(l / n);
    }
  return least;
}

/// True when the point lies inside (or on) the box.
inline bool containsPoint(const Box& box, const Vec3& p) { return distancePointBox(p, box) <= 0.0; }

/// True when the point lies within the capsule (or on its surface).
inline bool containsPoint(const Capsule& c, const Vec3& p) { return distancePointSegment(p, c.a, c.b) <= c.radius; }

/// Signed distance from `p` to the half-space's boundary: negative inside the solid.
inline double signedDistance(const HalfSpace& h, const Vec3& p) { return h.normal.dot(p) - h.offset; }

/// Covers a capsule by spheres whose centres are evenly spaced on its axis, at most `max_spacing_m` apart,
/// with the radius enlarged to sqrt(r^2 + (s/2)^2) so that the union of the spheres contains the whole
/// capsule (conservative). Writes at most `max_out` spheres to `out` and returns the count used.
/// Precondition: max_spacing_m > 0, max_out >= 2.
inline int coverCapsule(const Capsule& c, double max_spacing_m, Sphere* out, int max_out) {
  const double len = (c.b - c.a).norm();
  int n_gaps = std::max(1, static_cast<int>(std::ceil(len / max_spacing_m)));
  n_gaps = std::min(n_gaps, max_out - 1);
  const double s = len / n_gaps;
  const double r = std::sqrt(c.radius * c.radius + 0.25 * s * s);
  for (int i = 0; i <= n_gaps; ++i) {
    const double t = static_cast<double>(i) / n_gaps;
    out[i].center = c.a + t * (c.b - c.a);
    out[i].radius = r;
  }
  return n_gaps + 1;
}

}  // namespace naograsp::mapping
