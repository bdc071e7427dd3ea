#pragma once
/// \file The validity interface planning sees (after OMPL's split of state validity from motion
/// validity). The mapping module (OctoMap + FCL arm model) and the scenario obstacles implement it;
/// planning never includes PCL, OctoMap or FCL.

#include "naograsp/core/types.hpp"

namespace naograsp::planning {

/// Decides whether states and straight motions between them are collision-free.
/// Implementations must be thread-safe: const methods, no hidden mutable state.
class StateChecker {
 public:
  virtual ~StateChecker() = default;
  /// True if `q` lies inside the bounds and outside every obstacle.
  virtual bool isValid(const JointVector& q) const = 0;
  /// True if the whole straight segment from `a` to `b` is valid (both ends included).
  virtual bool isMotionValid(const JointVector& a, const JointVector& b) const = 0;
  /// True if isMotionValid is exact (a continuous test), false if it samples the segment. Path
  /// tightening, which drives edges onto obstacle boundaries where samples miss contacts, needs exact.
  virtual bool exactMotions() const { return false; }
};

}  // namespace naograsp::planning
