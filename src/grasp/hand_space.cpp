#include "naograsp/grasp/hand_space.hpp"

#include <algorithm>
#include <array>
#include <cmath>

#include "naograsp/core/sampling.hpp"
#include "naograsp/kinematics/inverse.hpp"

namespace naograsp::grasp {

HandIkMap::HandIkMap(const kinematics::ArmModel& arm, JointVector reference, const planning::StateChecker* checker,
                     int redundancy_samples)
    : arm_(arm), reference_(std::move(reference)), checker_(checker), samples_(std::max(1, redundancy_samples)) {}

bool HandIkMap::reachable(const Vec3& p) const { return kinematics::solvePositionIk(arm_, p, reference_).ok(); }

std::optional<JointVector> HandIkMap::solveNear(const Vec3& p, const JointVector& seed) const {
  // The exact nearest in-limits solution first: along a path it is the continuous choice.
  kinematics::PositionIkOptions options;
  options.redundancy_samples = samples_;
  auto nearest = kinematics::solvePositionIk(arm_, p, seed, options);
  if (!nearest.ok()) return std::nullopt;
  if (!checker_ || checker_->isValid(nearest.value())) return std::move(nearest).value();
  // Otherwise the other members of the redundant family, nearest to the seed first.
  struct Candidate {
    double distance;
    JointVector q;
  };
  std::vector<Candidate> candidates;
  candidates.reserve(static_cast<std::size_t>(4 * samples_));
  std::array<JointVector, 4> sols;
  const double lo = arm_.lowerLimits()[2], hi = arm_.upperLimits()[2];
  const double wrist = arm_.dof() > 4 ? seed[4] : 0.0;
  for (int k = 0; k < samples_; ++k) {
    const double yaw = lo + (hi - lo) * (k + 0.5) / samples_;
    const int n = kinematics::positionIkAtElbowYaw(arm_, p, yaw, wrist, sols);
    for (int i = 0; i < n; ++i) {
      if (!arm_.withinLimits(sols[i], 1e-9)) continue;
      candidates.push_back({(sols[i] - seed).squaredNorm(), sols[i]});
    }
  }
  std::sort(candidates.begin(), candidates.end(),
            [](const Candidate& a, const Candidate& b) { return a.distance < b.distance; });
  for (const auto& c : candidates)
    if (checker_->isValid(c.q)) return c.q;
  return std::nullopt;
}

HandSpaceChecker::HandSpaceChecker(const HandIkMap& ik, const planning::StateChecker& joint_checker,
                                   double resolution_m, double max_joint_jump_rad)
    : ik_(ik), joints_(joint_checker), resolution_m_(resolution_m), max_jump_rad_(max_joint_jump_rad) {}

bool HandSpaceChecker::isValid(const JointVector& p) const { return ik_.solve(Vec3(p[0], p[1], p[2])).has_value(); }

bool HandSpaceChecker::isMotionValid(const JointVector& a, const JointVector& b) const {
  const Vec3 pa(a[0], a[1], a[2]), pb(b[0], b[1], b[2]);
  const auto pieces = edgePieces((pb - pa).norm(), resolution_m_);
  if (!pieces) return false;  // never valid unless sampled at the resolution
  const std::int64_t n = *pieces;
  std::optional<JointVector> prev = ik_.solve(pa);
  if (!prev) return false;
  for (std::int64_t i = 1; i <= n; ++i) {
    const auto q = ik_.solve(pa + (pb - pa) * (static_cast<double>(i) / n));
    if (!q) return false;
    if ((*q - *prev).cwiseAbs().maxCoeff() > max_jump_rad_) return false;
    // The arm moves between the two samples in joint space; check that motion, not only the samples.
    if (!joints_.isMotionValid(*prev, *q)) return false;
    prev = q;
  }
  return true;
}

}  // namespace naograsp::grasp
