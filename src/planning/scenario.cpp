#include "naograsp/planning/scenario.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/validate.hpp"
#include "naograsp/core/yaml_util.hpp"

namespace naograsp::planning {

namespace {

std::string fmtVec(const JointVector& v) {
  std::ostringstream ss;
  ss << "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) ss << (i ? ", " : "") << v[i];
  ss << "]";
  return ss.str();
}

/// Reads a list of exactly `n` finite numbers at `key` of `m` (key path for messages: `path`).
JointVector readVector(YamlMap& m, const std::string& key, int n) {
  std::vector<double> v;
  m.require(key, v);
  if (static_cast<int>(v.size()) != n)
    m.fail(key, "has " + std::to_string(v.size()) + " values (expected " + std::to_string(n) + ", the dimension)");
  JointVector out(n);
  for (int i = 0; i < n; ++i) out[i] = v[i];
  return out;
}

Obstacle readObstacle(const YAML::Node& node, const std::string& source, const std::string& prefix, int odim) {
  YamlMap m(node, source, prefix);
  Obstacle o;
  int kinds = 0;
  if (m.has("polygon")) {
    ++kinds;
    o.kind = Obstacle::Kind::kPolygon;
    if (odim != 2) m.fail("polygon", "is only allowed in 2-D scenarios (dimension is " + std::to_string(odim) + ")");
    const YAML::Node p = m.node("polygon");
    if (!p.IsSequence() || p.size() < 3) m.fail("polygon", "must be a list of at least 3 [x, y] vertices");
    for (std::size_t i = 0; i < p.size(); ++i) {
      const YAML::Node v = p[i];
      if (!v.IsSequence() || v.size() != 2)
        m.fail("polygon", "vertex " + std::to_string(i + 1) + " must be [x, y] (dimension 2)");
      const std::string at = "polygon[" + std::to_string(i) + "]";
      o.polygon.emplace_back(m.number(at + "[0]", v[0]), m.number(at + "[1]", v[1]));
    }
    // Convex and simple: every turn has the same sign and the turns add up to one full revolution.
    const std::size_t n = o.polygon.size();
    double turn = 0.0;
    int sign = 0;
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector2d e1 = o.polygon[(i + 1) % n] - o.polygon[i];
      const Eigen::Vector2d e2 = o.polygon[(i + 2) % n] - o.polygon[(i + 1) % n];
      const double cross = e1.x() * e2.y() - e1.y() * e2.x();
      if (e1.norm() == 0.0) m.fail("polygon", "has repeated vertex " + std::to_string(i + 1));
      const int s = cross > 0 ? 1 : (cross < 0 ? -1 : 0);
      if (s == 0 || (sign != 0 && s != sign))
        m.fail("polygon", "is not strictly convex (turn at vertex " + std::to_string((i + 1) % n + 1) +
                              "; vertices must be in order around a convex shape)");
      sign = s;
      turn += std::atan2(cross, e1.dot(e2));
    }
    if (std::abs(std::abs(turn) - 2.0 * kPi) > 1e-6)
      m.fail("polygon", "is not simple (its edges wind around more than once)");
    if (sign < 0) std::reverse(o.polygon.begin(), o.polygon.end());
  }
  if (m.has("sphere")) {
    ++kinds;
    o.kind = Obstacle::Kind::kSphere;
    YamlMap s = m.map("sphere");
    o.center = readVector(s, "center", odim);
    s.require("radius", o.radius);
    s.check("radius", o.radius > 0.0, o.radius, "must be > 0");
    s.finish();
  }
  if (m.has("box")) {
    ++kinds;
    o.kind = Obstacle::Kind::kBox;
    YamlMap b = m.map("box");
    o.min = readVector(b, "min", odim);
    o.max = readVector(b, "max", odim);
    for (int i = 0; i < odim; ++i)
      if (!(o.min[i] < o.max[i])) b.fail("max", "must exceed min on every axis (axis " + std::to_string(i) + ")");
    b.finish();
  }
  if (kinds != 1) {
    m.finish();  // an unknown key explains itself best
    throw ConfigError(source + ": " + prefix.substr(0, prefix.size() - 1) +
                      " must have exactly one of polygon, sphere, box");
  }
  m.finish();
  return o;
}

}  // namespace

Scenario parseScenario(const std::string& text, const std::string& source) {
  YamlMap m(parseYaml(text, source), source);
  Scenario s;
  s.source = source;
  m.require("name", s.name);
  m.get("robot", s.robot);
  if (!s.robot.empty() && s.robot != "nao_right_arm")
    m.fail("robot", "= '" + s.robot + "' (known robots: nao_right_arm)");
  int dim = 0;
  m.require("dim", dim);
  if (dim < 2 || dim > 7) m.fail("dim", "= " + std::to_string(dim) + " (must be 2..7)");
  if (s.robot == "nao_right_arm" && dim != 4 && dim != 5)
    m.fail("dim", "= " + std::to_string(dim) + " (nao_right_arm plans 4 or 5 joints)");

  const YAML::Node b = m.node("bounds");
  if (!b.IsSequence() || static_cast<int>(b.size()) != dim)
    m.fail("bounds", "must be a list of " + std::to_string(dim) + " [low, high] pairs (one per dimension)");
  PlanProblem& p = s.problem;
  p.low.resize(dim);
  p.high.resize(dim);
  for (int i = 0; i < dim; ++i) {
    const YAML::Node pr = b[i];
    const std::string which = "axis " + std::to_string(i);
    if (!pr.IsSequence() || pr.size() != 2) m.fail("bounds", which + " must be a [low, high] pair");
    p.low[i] = m.number("bounds[" + std::to_string(i) + "][0]", pr[0]);
    p.high[i] = m.number("bounds[" + std::to_string(i) + "][1]", pr[1]);
    if (!std::isfinite(p.low[i]) || !std::isfinite(p.high[i]) || !(p.low[i] < p.high[i]))
      m.fail("bounds", which + " must have finite low < high");
  }
  p.start = readVector(m, "start", dim);
  p.goal = readVector(m, "goal", dim);
  for (const auto& [key, v] : {std::pair<const char*, const JointVector*>{"start", &p.start}, {"goal", &p.goal}})
    for (int i = 0; i < dim; ++i)
      if ((*v)[i] < p.low[i] || (*v)[i] > p.high[i]) {
        std::ostringstream ss;
        ss << "= " << fmtVec(*v) << " is outside the bounds on axis " << i << " (" << (*v)[i] << " not in ["
           << p.low[i] << ", " << p.high[i] << "])";
        m.fail(key, ss.str());
      }
  m.require("goal_radius", p.goal_radius);
  m.check("goal_radius", p.goal_radius >= 0.0, p.goal_radius, "must be >= 0");
  // Steps and resolutions are checked against the space's extent: the work they imply (tree sizes, states
  // per checked edge) must stay bounded, and a sample count must never overflow (edgePieces).
  double extent = 0.0;
  for (int i = 0; i < dim; ++i) extent = std::max(extent, p.high[i] - p.low[i]);
  const double min_step = extent * 1e-6;
  m.require("step", s.step);
  m.check("step", std::isfinite(s.step) && s.step >= min_step && s.step <= extent, s.step,
          "must be in [1e-6, 1] x the largest bounds extent (" + fmtNumber(extent) + ")");
  m.get("neighbor_radius", s.neighbor_radius);
  m.check("neighbor_radius", s.neighbor_radius > 0.0, s.neighbor_radius, "must be > 0");
  m.get("check_resolution", s.check_resolution);
  m.check("check_resolution",
          s.check_resolution == 0.0 || (std::isfinite(s.check_resolution) && s.check_resolution >= min_step &&
                                        s.check_resolution <= extent),
          s.check_resolution,
          "must be 0 (the default) or in [1e-6, 1] x the largest bounds extent (" + fmtNumber(extent) + ")");
  m.get("iterations", s.iterations);
  m.check("iterations", s.iterations > 0, s.iterations, "must be > 0");

  const int odim = s.robot.empty() ? dim : 3;  // robot scenarios: obstacles in the 3-D torso frame
  if (m.has("obstacles")) {
    const YAML::Node obs = m.node("obstacles");
    if (!obs.IsSequence()) m.fail("obstacles", "must be a list");
    for (std::size_t i = 0; i < obs.size(); ++i)
      s.obstacles.push_back(readObstacle(obs[i], source, "obstacles[" + std::to_string(i) + "].", odim));
  }
  if (!s.robot.empty()) {
    m.get("link_radius_m", s.link_radius_m);
    m.check("link_radius_m", s.link_radius_m > 0.0, s.link_radius_m, "must be > 0");
    YamlMap t = m.map("torso");
    s.torso_min = readVector(t, "min", 3);
    s.torso_max = readVector(t, "max", 3);
    t.finish();
  }
  if (m.has("reference")) {
    // Free-form figures for reports; only two numbers are used.
    const YAML::Node ref = m.node("reference");
    if (!ref.IsMap()) m.fail("reference", "must be a mapping");
    auto num = [&](const char* key, double& out) {
      if (!ref[key]) return;
      out = m.number(std::string("reference.") + key, ref[key]);
    };
    num("optimum_cost", s.optimum_cost);
    num("straight_line_bound", s.straight_line_bound);
  }
  m.finish();
  return s;
}

Scenario loadScenario(const std::string& path) {
  return parseScenario(readFile(path), path);
}

// ---- exact segment tests ----

bool segmentHitsSphere(const JointVector& a, const JointVector& b, const JointVector& c, double r) {
  const JointVector d = b - a;
  const double dd = d.squaredNorm();
  double t = dd > 0.0 ? (c - a).dot(d) / dd : 0.0;
  t = std::clamp(t, 0.0, 1.0);
  return (a + t * d - c).squaredNorm() <= r * r;
}

bool segmentHitsBox(const JointVector& a, const JointVector& b, const JointVector& lo, const JointVector& hi) {
  double t0 = 0.0, t1 = 1.0;
  for (Eigen::Index i = 0; i < a.size(); ++i) {
    const double d = b[i] - a[i];
    if (d == 0.0) {
      if (a[i] < lo[i] || a[i] > hi[i]) return false;
      continue;
    }
    double ta = (lo[i] - a[i]) / d, tb = (hi[i] - a[i]) / d;
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
    if (t0 > t1) return false;
  }
  return true;
}

bool segmentHitsPolygon(const JointVector& a, const JointVector& b, const std::vector<Eigen::Vector2d>& poly) {
  const std::size_t n = poly.size();
  auto separated = [&](double nx, double ny) {
    double pmin = std::numeric_limits<double>::infinity(), pmax = -pmin;
    for (const auto& v : poly) {
      const double p = nx * v.x() + ny * v.y();
      pmin = std::min(pmin, p);
      pmax = std::max(pmax, p);
    }
    const double sa = nx * a[0] + ny * a[1], sb = nx * b[0] + ny * b[1];
    return std::min(sa, sb) > pmax || std::max(sa, sb) < pmin;
  };
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d e = poly[(i + 1) % n] - poly[i];
    if (separated(e.y(), -e.x())) return false;
  }
  const double dx = b[0] - a[0], dy = b[1] - a[1];
  if ((dx != 0.0 || dy != 0.0) && separated(-dy, dx)) return false;
  return true;
}

ScenarioChecker::ScenarioChecker(const Scenario& scenario)
    : problem_(scenario.problem), obstacles_(scenario.obstacles) {
  if (!scenario.robot.empty())
    throw ConfigError(scenario.source + ": robot = " + scenario.robot +
                      " (a robot scenario needs the robot's checker, not the point-robot one)");
}

bool ScenarioChecker::isValid(const JointVector& q) const { return isMotionValid(q, q); }

bool ScenarioChecker::isMotionValid(const JointVector& a, const JointVector& b) const {
  // The bounds box is convex: the segment stays inside iff both ends do.
  for (Eigen::Index i = 0; i < a.size(); ++i)
    if (a[i] < problem_.low[i] || a[i] > problem_.high[i] || b[i] < problem_.low[i] || b[i] > problem_.high[i])
      return false;
  for (const Obstacle& o : obstacles_) {
    switch (o.kind) {
      case Obstacle::Kind::kPolygon:
        if (segmentHitsPolygon(a, b, o.polygon)) return false;
        break;
      case Obstacle::Kind::kSphere:
        if (segmentHitsSphere(a, b, o.center, o.radius)) return false;
        break;
      case Obstacle::Kind::kBox:
        if (segmentHitsBox(a, b, o.min, o.max)) return false;
        break;
    }
  }
  return true;
}

}  // namespace naograsp::planning
