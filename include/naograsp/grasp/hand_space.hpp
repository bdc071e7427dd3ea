#pragma once
/// \file Planning in Cartesian hand-position space with the whole arm checked (paper sec. IV: "the path is
/// planned in Cartesian space, then every path point goes through inverse kinematics"). A hand position p
/// maps to joints by a deterministic IK map q(p): among the in-limits position-IK solutions (the family
/// over the redundant elbow yaw, sampled, plus the exact nearest one) the one nearest to a fixed reference
/// posture whose arm is collision-free. A state is valid when q(p) exists; an edge is valid when every
/// sample at `resolution_m` is valid, consecutive samples' joints differ by at most `max_joint_jump_rad`
/// (so an edge never hides a branch switch of the IK) and the joint motion between them is free.

#include <memory>
#include <array>
#include <mutex>
#include <optional>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include "naograsp/kinematics/arm_model.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/planning/state_checker.hpp"

namespace naograsp::grasp {

/// The IK map q(p): the collision-free in-limits position-IK solution nearest to `reference`.
class HandIkMap {
 public:
  /// `checker` (may be null: every in-limits solution counts as free) must outlive this object.
  /// `redundancy_samples` elbow-yaw values are tried besides the exact nearest solution.
  HandIkMap(const kinematics::ArmModel& arm, JointVector reference, const planning::StateChecker* checker = nullptr,
            int redundancy_samples = 32);
  /// Joints placing the hand point at p (torso frame), or nullopt if no free in-limits solution exists.
  /// Answers are remembered per point (bit for bit): planners ask for the same points again and again (a
  /// new tree node, then each edge to it; the path's points when it is converted), and the answer is a
  /// deterministic function of p, so a repeated question costs a lookup (thread-safe).
  std::optional<JointVector> solve(const Vec3& p) const;
  /// As solve, but nearest to `seed` instead of the reference (for continuity along a path).
  std::optional<JointVector> solveNear(const Vec3& p, const JointVector& seed) const;
  /// True if some in-limits solution reaches p, free or not.
  bool reachable(const Vec3& p) const;
  const JointVector& reference() const { return reference_; }
  const kinematics::ArmModel& arm() const { return arm_; }
  /// The checker every returned solution passed (null: none).
  const planning::StateChecker* checker() const { return checker_; }
  /// True only if no free solution can place the hand at p because the hand itself is certainly in
  /// collision there (mapping::FastArmChecker::handPointBlocked; false without an arm checker).
  bool handBlocked(const Vec3& p) const { return arm_checker_ && arm_checker_->handPointBlocked(p); }

 private:
  kinematics::ArmModel arm_;
  JointVector reference_;
  const planning::StateChecker* checker_;
  const mapping::ArmStateChecker* arm_checker_;  ///< checker_ when it is the arm model's checker.
  int samples_;
  struct PointHash {
    std::size_t operator()(const Vec3& p) const noexcept;
  };
  struct PointEq {
    bool operator()(const Vec3& a, const Vec3& b) const noexcept;
  };
  /// solve()'s answers so far (bounded: cleared when it grows past a limit).
  struct Cache {
    std::mutex mutex;
    std::unordered_map<Vec3, std::optional<JointVector>, PointHash, PointEq> answers;
  };
  std::unique_ptr<Cache> cache_ = std::make_unique<Cache>();
};

/// planning::StateChecker over 3-D hand positions. Thread-safe (const; the arm checker is thread-safe).
class HandSpaceChecker final : public planning::StateChecker {
 public:
  /// `joint_checker` decides arm states (limits + collisions); it must outlive this object.
  HandSpaceChecker(const HandIkMap& ik, const planning::StateChecker& joint_checker, double resolution_m,
                   double max_joint_jump_rad);
  bool isValid(const JointVector& p) const override;
  bool isMotionValid(const JointVector& a, const JointVector& b) const override;
  /// True if an edge check of this object has already found the joint motion from qa to qb (these exact
  /// values, this direction) valid with `joint_checker`: joint_checker.isMotionValid(qa, qb) would say true
  /// (a deterministic verdict, remembered), so a path's conversion to joints need not check it again.
  /// Bounded memory (forgotten past a limit); thread-safe.
  bool knownValidMotion(const JointVector& qa, const JointVector& qb) const;

 private:
  void rememberValidMotion(const JointVector& qa, const JointVector& qb) const;
  const HandIkMap& ik_;
  const planning::StateChecker& joints_;
  double resolution_m_;
  double max_jump_rad_;
  /// A joint motion as (qa, qb) concatenated, compared bit for bit (no allocation per lookup).
  struct MotionKey {
    std::array<double, 2 * JointVector::MaxRowsAtCompileTime> v{};
    int n = 0;
    bool operator==(const MotionKey& o) const noexcept;
  };
  struct MotionHash {
    std::size_t operator()(const MotionKey& k) const noexcept;
  };
  static MotionKey keyOf(const JointVector& qa, const JointVector& qb) noexcept;
  /// The joint motions found valid so far.
  struct Motions {
    std::mutex mutex;
    std::unordered_set<MotionKey, MotionHash> valid;
  };
  std::unique_ptr<Motions> motions_ = std::make_unique<Motions>();
};

}  // namespace naograsp::grasp
