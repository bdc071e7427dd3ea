#pragma once
/// \file The validity interface (after OMPL's split of state validity from motion validity). It lives in
/// core so that the modules implementing it (mapping: the OctoMap + FCL arm model) and the one using it
/// (planning) need not know each other; planning re-exports it as planning::StateChecker.

#include "naograsp/core/progress.hpp"
#include "naograsp/core/types.hpp"

#include <utility>

namespace naograsp {

/// Decides whether states and straight motions between them are collision-free.
/// Implementations must be thread-safe: const methods, no hidden mutable state.
class StateChecker {
 public:
  virtual ~StateChecker() = default;
  /// True if `q` lies inside the bounds and outside every obstacle.
  virtual bool isValid(const JointVector& q) const = 0;
  /// True if the whole straight segment from `a` to `b` is valid (both ends included).
  virtual bool isMotionValid(const JointVector& a, const JointVector& b) const = 0;
  /// isMotionValid(a, b) when the caller already knows isValid(a) and isValid(b): implementations may
  /// skip re-checking the two ends (the default checks everything).
  virtual bool isMotionValidBetweenValid(const JointVector& a, const JointVector& b) const {
    return isMotionValid(a, b);
  }
  /// True if isMotionValid is exact (a continuous test), false if it samples the segment. Path
  /// tightening, which drives edges onto obstacle boundaries where samples miss contacts, needs exact.
  virtual bool exactMotions() const { return false; }

  /// A stop request polled inside long motion checks (thousands of sampled states), so that a signal is
  /// honoured within milliseconds even in the middle of one edge. A motion check that sees the request
  /// answers "not valid": a stopped run never accepts an edge it did not finish checking. Set it before
  /// the checker is used (not thread-safe against concurrent checks); wrappers forward it.
  virtual void setCancel(CancelFn cancel) { cancel_ = std::move(cancel); }

 protected:
  /// True when a stop was requested (see setCancel).
  bool cancelRequested() const { return cancel_ && cancel_(); }

 private:
  CancelFn cancel_;
};

}  // namespace naograsp
