#include "naograsp/grasp/hand_space.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>

#include "naograsp/core/sampling.hpp"
#include "naograsp/kinematics/inverse.hpp"

namespace naograsp::grasp {

HandIkMap::HandIkMap(const kinematics::ArmModel& arm, JointVector reference, const planning::StateChecker* checker,
                     int redundancy_samples)
    : arm_(arm),
      reference_(std::move(reference)),
      checker_(checker),
      arm_checker_(dynamic_cast<const mapping::ArmStateChecker*>(checker)),
      samples_(std::max(1, redundancy_samples)) {}

namespace {
// Hash of n doubles' bit patterns (the keys are compared bit for bit: -0.0 and 0.0 differ, NaN never matches).
std::size_t hashBits(const double* x, int n, std::size_t h) noexcept {
  for (int i = 0; i < n; ++i) {
    std::uint64_t bits;
    std::memcpy(&bits, &x[i], sizeof bits);
    h ^= std::hash<std::uint64_t>()(bits) + 0x9e3779b97f4a7c15ull + (h << 6) + (h >> 2);
  }
  return h;
}
}  // namespace

std::size_t HandIkMap::PointHash::operator()(const Vec3& p) const noexcept { return hashBits(p.data(), 3, 0); }

bool HandIkMap::PointEq::operator()(const Vec3& a, const Vec3& b) const noexcept {
  return std::memcmp(a.data(), b.data(), 3 * sizeof(double)) == 0;
}

std::optional<JointVector> HandIkMap::solve(const Vec3& p) const {
  constexpr std::size_t kMaxEntries = 1 << 16;
  {
    const std::lock_guard<std::mutex> lock(cache_->mutex);
    const auto it = cache_->answers.find(p);
    if (it != cache_->answers.end()) return it->second;
  }
  auto q = solveNear(p, reference_);
  const std::lock_guard<std::mutex> lock(cache_->mutex);
  if (cache_->answers.size() >= kMaxEntries) cache_->answers.clear();
  cache_->answers.emplace(p, q);
  return q;
}

bool HandIkMap::reachable(const Vec3& p) const { return kinematics::solvePositionIk(arm_, p, reference_).ok(); }

std::optional<JointVector> HandIkMap::solveNear(const Vec3& p, const JointVector& seed) const {
  // A hand certainly in collision at p: every candidate below would be rejected by the checker.
  if (handBlocked(p)) return std::nullopt;
  // The exact nearest in-limits solution first: along a path it is the continuous choice.
  auto nearest = kinematics::solvePositionIk(arm_, p, seed);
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
  // The edge is valid when every sample has a solution, consecutive solutions differ by at most the
  // jump and the joint motion between them is free: a conjunction of deterministic tests, so the order
  // in which they run changes the cost, never the answer. Cheapest first: the hand point alone (a hand
  // certainly in collision has no free solution), then the IK of every sample (ends, then by bisection),
  // the jumps, and last the joint motions.
  auto at = [&](std::int64_t i) -> Vec3 { return pa + (pb - pa) * (static_cast<double>(i) / n); };
  for (std::int64_t i = 0; i <= n; ++i)
    if (ik_.handBlocked(at(i))) return false;
  std::vector<JointVector> q(static_cast<std::size_t>(n + 1));
  // A stop request ends the edge as "not valid" within 32 IK solutions or one joint motion.
  std::int64_t solved = 0;
  auto solve = [&](std::int64_t i) {
    if ((++solved & 31) == 0 && cancelRequested()) return false;
    auto s = ik_.solve(at(i));
    if (!s) return false;
    q[static_cast<std::size_t>(i)] = std::move(*s);
    return true;
  };
  // Between two solved samples j < k the jumps of the k - j steps add up to at least |q_k - q_j| (per
  // joint), so |q_k - q_j| > (k - j) * max_jump already means some step jumps too far: the edge is
  // rejected before the samples between are solved (the bound is padded against rounding, so it never
  // rejects an edge the step-by-step test below would pass).
  auto spanOk = [&](std::int64_t j, std::int64_t k) {
    const double bound = static_cast<double>(k - j) * max_jump_rad_;
    return (q[k] - q[j]).cwiseAbs().maxCoeff() <= bound * (1.0 + 1e-9) + 1e-12;
  };
  if (!solve(0) || !solve(n)) return false;
  if (!spanOk(0, n)) return false;
  std::int64_t top = 1;
  while (top * 2 < n) top *= 2;
  for (std::int64_t s = top; s >= 1; s /= 2)
    for (std::int64_t i = s; i < n; i += 2 * s) {
      if ((i / s) % 2 != 1) continue;
      if (!solve(i)) return false;
      // Solved so far: 0, n and the multiples of 2s, so i - s and min(i + s, n) are.
      if (!spanOk(i - s, i) || !spanOk(i, std::min(i + s, n))) return false;
    }
  for (std::int64_t i = 1; i <= n; ++i)
    if ((q[i] - q[i - 1]).cwiseAbs().maxCoeff() > max_jump_rad_) return false;
  // The arm moves between the two samples in joint space; check that motion, not only the samples. The
  // samples themselves passed the joint checker inside the IK map when it is this checker.
  const bool ends_valid = ik_.checker() == &joints_;
  for (std::int64_t i = 1; i <= n; ++i) {
    if (cancelRequested()) return false;
    if (knownValidMotion(q[i - 1], q[i])) continue;
    const bool ok = ends_valid ? joints_.isMotionValidBetweenValid(q[i - 1], q[i]) : joints_.isMotionValid(q[i - 1], q[i]);
    if (!ok) return false;
    rememberValidMotion(q[i - 1], q[i]);
  }
  return true;
}

HandSpaceChecker::MotionKey HandSpaceChecker::keyOf(const JointVector& qa, const JointVector& qb) noexcept {
  MotionKey k;
  k.n = static_cast<int>(qa.size() + qb.size());
  std::copy(qa.data(), qa.data() + qa.size(), k.v.begin());
  std::copy(qb.data(), qb.data() + qb.size(), k.v.begin() + qa.size());
  return k;
}

bool HandSpaceChecker::MotionKey::operator==(const MotionKey& o) const noexcept {
  return n == o.n && std::memcmp(v.data(), o.v.data(), std::size_t(n) * sizeof(double)) == 0;
}

std::size_t HandSpaceChecker::MotionHash::operator()(const MotionKey& k) const noexcept {
  return hashBits(k.v.data(), k.n, std::size_t(k.n));
}

bool HandSpaceChecker::knownValidMotion(const JointVector& qa, const JointVector& qb) const {
  // Bit-for-bit keys, as with the IK map's cache.
  const MotionKey key = keyOf(qa, qb);
  const std::lock_guard<std::mutex> lock(motions_->mutex);
  return motions_->valid.count(key) != 0;
}

void HandSpaceChecker::rememberValidMotion(const JointVector& qa, const JointVector& qb) const {
  constexpr std::size_t kMaxEntries = 1 << 16;
  const MotionKey key = keyOf(qa, qb);
  const std::lock_guard<std::mutex> lock(motions_->mutex);
  if (motions_->valid.size() >= kMaxEntries) motions_->valid.clear();
  motions_->valid.insert(key);
}

}  // namespace naograsp::grasp
