#include "app_plan_arm.hpp"

#include <algorithm>
#include <cmath>

#include "naograsp/core/error.hpp"
#include "naograsp/core/sampling.hpp"
#include "naograsp/kinematics/forward.hpp"

namespace naograsp::app {

namespace {
double pointBoxDistance(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  return (p - p.cwiseMax(lo).cwiseMin(hi)).norm();
}
double segmentPointDistance(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 d = b - a;
  const double dd = d.squaredNorm();
  const double t = dd > 0 ? std::clamp((c - a).dot(d) / dd, 0.0, 1.0) : 0.0;
  return (a + t * d - c).norm();
}
}  // namespace

double segmentBoxDistance(const Vec3& a, const Vec3& b, const Vec3& lo, const Vec3& hi) {
  // f(t) = dist(a + t (b - a), box) is convex: golden-section search finds its minimum.
  const double g = 0.5 * (std::sqrt(5.0) - 1.0);
  double l = 0.0, h = 1.0;
  double x1 = h - g * (h - l), x2 = l + g * (h - l);
  auto f = [&](double t) { return pointBoxDistance(a + t * (b - a), lo, hi); };
  double f1 = f(x1), f2 = f(x2);
  const double len = (b - a).norm();
  while ((h - l) * len > 1e-9) {
    if (f1 == 0.0 || f2 == 0.0) return 0.0;
    if (f1 < f2) {
      h = x2;
      x2 = x1;
      f2 = f1;
      x1 = h - g * (h - l);
      f1 = f(x1);
    } else {
      l = x1;
      x1 = x2;
      f1 = f2;
      x2 = l + g * (h - l);
      f2 = f(x2);
    }
  }
  return std::min({f1, f2, f(0.0), f(1.0)});
}

ArmScenarioChecker::ArmScenarioChecker(const planning::Scenario& s)
    : model_(kinematics::ArmModel::nao(kinematics::Side::kRight, s.dim())),
      problem_(s.problem),
      obstacles_(s.obstacles),
      torso_min_(s.torso_min.head<3>()),
      torso_max_(s.torso_max.head<3>()),
      radius_(s.link_radius_m),
      resolution_(s.check_resolution > 0 ? s.check_resolution : 0.02) {
  if (s.robot != "nao_right_arm") throw ConfigError(s.source + ": robot must be nao_right_arm for the arm checker");
  for (int i = 0; i < s.dim(); ++i)
    if (s.problem.low[i] < model_.lowerLimits()[i] - 1e-9 || s.problem.high[i] > model_.upperLimits()[i] + 1e-9)
      throw ConfigError(s.source + ": bounds axis " + std::to_string(i) + " exceeds the joint limits of " +
                        model_.jointNames()[i]);
}

std::array<Vec3, 4> ArmScenarioChecker::linkPoints(const JointVector& q) const {
  kinematics::ArmData data(model_);
  kinematics::forwardKinematics(model_, q, data);
  using kinematics::ArmLink;
  return {data.T_torso_link[static_cast<int>(ArmLink::kShoulder)].translation(),
          data.T_torso_link[static_cast<int>(ArmLink::kElbow)].translation(),
          data.T_torso_link[static_cast<int>(ArmLink::kWrist)].translation(),
          data.T_torso_link[static_cast<int>(ArmLink::kHand)].translation()};
}

bool ArmScenarioChecker::isValid(const JointVector& q) const {
  for (int i = 0; i < q.size(); ++i)
    if (q[i] < problem_.low[i] || q[i] > problem_.high[i]) return false;
  const auto p = linkPoints(q);
  for (int l = 0; l < 3; ++l) {
    // The upper arm starts at the shoulder, which sits against the torso: test it from a radius out.
    Vec3 a = p[l];
    if (l == 0) a = p[0] + (p[1] - p[0]).normalized() * radius_;
    if (segmentBoxDistance(a, p[l + 1], torso_min_, torso_max_) <= radius_) return false;
    for (const auto& o : obstacles_) {
      if (o.kind == planning::Obstacle::Kind::kBox) {
        if (segmentBoxDistance(a, p[l + 1], o.min.head<3>(), o.max.head<3>()) <= radius_) return false;
      } else if (o.kind == planning::Obstacle::Kind::kSphere) {
        if (segmentPointDistance(a, p[l + 1], o.center.head<3>()) <= radius_ + o.radius) return false;
      }
    }
  }
  return true;
}

bool ArmScenarioChecker::isMotionValid(const JointVector& a, const JointVector& b) const {
  const double span = (b - a).cwiseAbs().maxCoeff();
  const auto pieces = edgePieces(span, resolution_);
  if (!pieces) return false;  // an edge that cannot be sampled at the resolution is never called valid
  const std::int64_t n = *pieces;
  for (std::int64_t i = 0; i <= n; ++i)
    if (!isValid(a + (b - a) * (static_cast<double>(i) / n))) return false;
  return true;
}

}  // namespace naograsp::app
