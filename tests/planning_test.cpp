// Tests of the planning module: the grid search against brute force, the scenario loader's strictness,
// and planner properties (paths start at the start, end in the goal ball, every edge re-validated by an
// independent exact segment test written here; cost never rises; never below the known optimum; same
// seed same path; impossible problems fail cleanly; invalid start/goal reported before planning).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "naograsp/core/error.hpp"
#include "naograsp/core/rng.hpp"
#include "naograsp/planning/plan.hpp"
#include "naograsp/planning/planner.hpp"
#include "naograsp/planning/scenario.hpp"
#include "naograsp/planning/spatial_grid.hpp"
#include "test_support.hpp"

namespace naograsp::planning {
namespace {

std::string scenarioPath(const std::string& name) {
  return test::sourceDir() + "/tests/data/scenarios/" + name;
}

// ---- An independent exact collision test (Cyrus-Beck clipping against half-spaces, and the sphere's
// quadratic), deliberately different from the library's separating-axis / closest-point code. ----

/// Clips the parameter interval [t0, t1] of a + t d against n.x <= h; false if it becomes empty.
bool clip(const JointVector& a, const JointVector& d, const JointVector& n, double h, double& t0, double& t1) {
  const double num = h - n.dot(a), den = n.dot(d);
  if (den == 0.0) return num >= 0.0;
  const double t = num / den;
  if (den > 0.0) t1 = std::min(t1, t);
  else t0 = std::max(t0, t);
  return t0 <= t1;
}

bool independentHit(const Obstacle& o, const JointVector& a, const JointVector& b) {
  const JointVector d = b - a;
  const int n = static_cast<int>(a.size());
  double t0 = 0.0, t1 = 1.0;
  switch (o.kind) {
    case Obstacle::Kind::kPolygon: {
      // Centroid is inside; each edge gives a half-plane containing it.
      Eigen::Vector2d c = Eigen::Vector2d::Zero();
      for (const auto& v : o.polygon) c += v;
      c /= static_cast<double>(o.polygon.size());
      for (std::size_t i = 0; i < o.polygon.size(); ++i) {
        const Eigen::Vector2d p = o.polygon[i], q = o.polygon[(i + 1) % o.polygon.size()];
        JointVector nn(2);
        nn << -(q - p).y(), (q - p).x();
        double h = nn[0] * p.x() + nn[1] * p.y();
        if (nn[0] * c.x() + nn[1] * c.y() > h) {
          nn = -nn;
          h = -h;
        }
        if (!clip(a, d, nn, h, t0, t1)) return false;
      }
      return true;
    }
    case Obstacle::Kind::kBox: {
      for (int i = 0; i < n; ++i) {
        JointVector e = JointVector::Zero(n);
        e[i] = 1.0;
        if (!clip(a, d, e, o.max[i], t0, t1)) return false;
        if (!clip(a, d, -e, -o.min[i], t0, t1)) return false;
      }
      return true;
    }
    case Obstacle::Kind::kSphere: {
      const JointVector f = a - o.center;
      const double A = d.squaredNorm(), B = 2 * f.dot(d), C = f.squaredNorm() - o.radius * o.radius;
      if (C <= 0.0) return true;  // a inside
      if (A == 0.0) return false;
      const double disc = B * B - 4 * A * C;
      if (disc < 0.0) return false;
      const double s0 = (-B - std::sqrt(disc)) / (2 * A), s1 = (-B + std::sqrt(disc)) / (2 * A);
      return s1 >= 0.0 && s0 <= 1.0;
    }
  }
  return true;
}

bool independentValid(const Scenario& s, const JointVector& a, const JointVector& b) {
  for (int i = 0; i < s.dim(); ++i) {
    if (a[i] < s.problem.low[i] - 1e-12 || a[i] > s.problem.high[i] + 1e-12) return false;
    if (b[i] < s.problem.low[i] - 1e-12 || b[i] > s.problem.high[i] + 1e-12) return false;
  }
  for (const auto& o : s.obstacles)
    if (independentHit(o, a, b)) return false;
  return true;
}

void expectValidPath(const Scenario& s, const PlanResult& r) {
  ASSERT_TRUE(r.solved()) << r.message;
  ASSERT_GE(r.path.size(), 2u);
  EXPECT_LT((r.path.front() - s.problem.start).norm(), 1e-12) << "path must start at the start";
  EXPECT_LE((r.path.back() - s.problem.goal).norm(), s.problem.goal_radius + 1e-9) << "path must end in the goal";
  for (std::size_t i = 0; i + 1 < r.path.size(); ++i)
    ASSERT_TRUE(independentValid(s, r.path[i], r.path[i + 1]))
        << "edge " << i << " collides: " << r.path[i].transpose() << " -> " << r.path[i + 1].transpose();
  // Only the last point may lie in the goal ball (cost is measured to the first point inside it).
  for (std::size_t i = 0; i + 1 < r.path.size(); ++i)
    ASSERT_GT((r.path[i] - s.problem.goal).norm(), s.problem.goal_radius - 1e-9) << "point " << i;
  EXPECT_NEAR(r.cost, pathLength(r.path), 1e-9);
  EXPECT_GE(r.cost, (s.problem.goal - s.problem.start).norm() - s.problem.goal_radius - 1e-9);
  for (std::size_t i = 1; i < r.cost_history.size(); ++i) {
    ASSERT_LE(r.cost_history[i].cost, r.cost_history[i - 1].cost) << "best cost rose at sample " << i;
    ASSERT_GE(r.cost_history[i].time_s, r.cost_history[i - 1].time_s);
  }
  ASSERT_FALSE(r.cost_history.empty());
  EXPECT_DOUBLE_EQ(r.cost_history.back().cost, r.cost);
  EXPECT_DOUBLE_EQ(r.cost_history.front().cost, r.first_solution_cost);
}

// ---- grid ----

TEST(SpatialGrid, NearAndNearestEqualBruteForceOnRandomSets) {
  Rng rng(11);
  for (int dim = 2; dim <= 7; ++dim) {
    for (double cell : {0.05, 0.3, 2.0}) {
      double low[7], high[7];
      for (int i = 0; i < dim; ++i) {
        low[i] = -1.0 - i;
        high[i] = 1.0 + 0.5 * i;
      }
      SpatialGrid g(dim, low, high, cell);
      std::vector<double> pts;
      const int n = 600;
      for (int id = 0; id < n; ++id) {
        for (int i = 0; i < dim; ++i) pts.push_back(rng.uniform(low[i], high[i]));
        g.insert(id, pts.data() + static_cast<std::size_t>(id) * dim);
      }
      std::vector<int> got;
      for (int q = 0; q < 200; ++q) {
        double x[7];
        // Some queries outside the bounds, to exercise clamping.
        for (int i = 0; i < dim; ++i) x[i] = rng.uniform(low[i] - 0.3, high[i] + 0.3);
        const double r = rng.uniform(0.0, 1.2);
        g.near(pts.data(), x, r, got);
        std::vector<int> want;
        int best = -1;
        double bd = std::numeric_limits<double>::infinity();
        for (int id = 0; id < n; ++id) {
          double d2 = 0;
          for (int i = 0; i < dim; ++i) d2 += (pts[id * dim + i] - x[i]) * (pts[id * dim + i] - x[i]);
          if (d2 <= r * r) want.push_back(id);
          if (d2 < bd) {
            bd = d2;
            best = id;
          }
        }
        std::sort(got.begin(), got.end());
        ASSERT_EQ(got, want) << "dim " << dim << " cell " << cell << " query " << q;
        ASSERT_EQ(g.nearest(pts.data(), x), best) << "dim " << dim << " cell " << cell << " query " << q;
      }
    }
  }
}

TEST(SpatialGrid, HashedModeWithHugeCellCountStaysExact) {
  // 1e-3 cells over [0, 100]^3 is 1e15 cells: the table is hashed and collisions must be filtered.
  const double low[3] = {0, 0, 0}, high[3] = {100, 100, 100};
  SpatialGrid g(3, low, high, 1e-3);
  Rng rng(5);
  std::vector<double> pts;
  for (int id = 0; id < 3000; ++id) {
    for (int i = 0; i < 3; ++i) pts.push_back(rng.uniform(0.0, 0.05));  // dense corner: many per bucket
    g.insert(id, &pts[id * 3]);
  }
  std::vector<int> got;
  for (int q = 0; q < 50; ++q) {
    const double x[3] = {rng.uniform(0, 0.05), rng.uniform(0, 0.05), rng.uniform(0, 0.05)};
    g.near(pts.data(), x, 0.004, got);
    std::vector<int> want;
    for (int id = 0; id < 3000; ++id) {
      const double d2 = std::pow(pts[id * 3] - x[0], 2) + std::pow(pts[id * 3 + 1] - x[1], 2) +
                        std::pow(pts[id * 3 + 2] - x[2], 2);
      if (d2 <= 0.004 * 0.004) want.push_back(id);
    }
    std::sort(got.begin(), got.end());
    ASSERT_EQ(got, want);
  }
}

// ---- scenarios ----

TEST(Scenario, LoadsTheSharedScenarios) {
  const Scenario a = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  EXPECT_EQ(a.dim(), 2);
  EXPECT_EQ(a.obstacles.size(), 2u);
  EXPECT_DOUBLE_EQ(a.optimum_cost, 53.266);
  const Scenario b = loadScenario(scenarioPath("box3d_four_spheres.yaml"));
  EXPECT_EQ(b.dim(), 3);
  EXPECT_EQ(b.obstacles.size(), 4u);
  EXPECT_TRUE(std::isnan(b.optimum_cost));
  // Both problems are blocked on the straight line, as their files say.
  for (const Scenario* s : {&a, &b}) {
    ScenarioChecker c(*s);
    EXPECT_FALSE(c.isMotionValid(s->problem.start, s->problem.goal)) << s->name;
    EXPECT_TRUE(c.isValid(s->problem.start));
    EXPECT_TRUE(c.isValid(s->problem.goal));
  }
}

TEST(Scenario, TheRepositoryCopiesMatchTheSharedFiles) {
  NAOGRASP_REQUIRE_SHARED("scenarios/plane2d_two_quads.yaml");
  for (const char* f : {"plane2d_two_quads.yaml", "box3d_four_spheres.yaml"}) {
    const Scenario ours = loadScenario(scenarioPath(f));
    const Scenario theirs = loadScenario(test::sharedDir() + "/scenarios/" + f);
    EXPECT_EQ(ours.name, theirs.name);
    EXPECT_EQ(ours.obstacles.size(), theirs.obstacles.size());
    EXPECT_EQ(ours.problem.start, theirs.problem.start);
  }
}

std::string loadError(const std::string& text) {
  try {
    parseScenario(text, "bad.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "no error";
}

const char* kBase2d =
    "name: t\ndim: 2\nbounds: [[0, 10], [0, 10]]\nstart: [1, 1]\ngoal: [9, 9]\ngoal_radius: 0.5\nstep: 0.5\n";

TEST(Scenario, RejectsBadInputNamingFileKeyAndReason) {
  auto has = [](const std::string& msg, const std::string& part) {
    return msg.find(part) != std::string::npos;
  };
  std::string m = loadError(std::string(kBase2d) + "obstacles:\n  - polygon: [[1,1],[5,1],[2,2],[1,5]]\n");
  EXPECT_TRUE(has(m, "bad.yaml: obstacles[0].polygon is not strictly convex")) << m;
  m = loadError(std::string(kBase2d) + "obstacles:\n  - polygon: [[0,0],[2,0],[0,2],[2,2]]\n");
  EXPECT_TRUE(has(m, "obstacles[0].polygon")) << m;
  m = loadError(std::string(kBase2d) + "obstacles:\n  - sphere: {center: [1, 2, 3], radius: 1}\n");
  EXPECT_TRUE(has(m, "bad.yaml: obstacles[0].sphere.center has 3 values (expected 2")) << m;
  m = loadError("name: t\ndim: 2\nbounds: [[0, 10], [0, 10]]\nstart: [1, 1, 1]\ngoal: [9, 9]\ngoal_radius: 1\nstep: 1\n");
  EXPECT_TRUE(has(m, "bad.yaml: start has 3 values (expected 2")) << m;
  m = loadError("name: t\ndim: 3\nbounds: [[0, 10], [0, 10]]\nstart: [1, 1]\ngoal: [9, 9]\ngoal_radius: 1\nstep: 1\n");
  EXPECT_TRUE(has(m, "bad.yaml: bounds must be a list of 3")) << m;
  m = loadError("name: t\ndim: 2\nbounds: [[0, 10], [0, 10]]\nstart: [11, 1]\ngoal: [9, 9]\ngoal_radius: 1\nstep: 1\n");
  EXPECT_TRUE(has(m, "bad.yaml: start = [11, 1] is outside the bounds on axis 0")) << m;
  m = loadError(std::string(kBase2d) + "colour: red\n");
  EXPECT_TRUE(has(m, "bad.yaml") && has(m, "colour")) << m;
  m = loadError(std::string(kBase2d) + "obstacles:\n  - sphere: {center: [1, 2], radius: 1, mass: 2}\n");
  EXPECT_TRUE(has(m, "obstacles[0].sphere.mass")) << m;
  m = loadError(std::string(kBase2d) + "step_size: 2\n");
  EXPECT_TRUE(has(m, "step_size")) << m;
  m = loadError("name: t\ndim: 8\n");
  EXPECT_TRUE(has(m, "bad.yaml: dim = 8 (must be 2..7)")) << m;
  m = loadError(std::string(kBase2d) + "obstacles:\n  - box: {min: [3, 3], max: [2, 4]}\n");
  EXPECT_TRUE(has(m, "obstacles[0].box.max must exceed min")) << m;
  m = loadError("name: t\ndim: 3\nbounds: [[0,1],[0,1],[0,1]]\nstart: [0,0,0]\ngoal: [1,1,1]\ngoal_radius: 0\n"
                "step: 1\nobstacles:\n  - polygon: [[0,0],[1,0],[0,1]]\n");
  EXPECT_TRUE(has(m, "polygon is only allowed in 2-D")) << m;
  EXPECT_THROW(loadScenario("/nonexistent/x.yaml"), IoError);
}

TEST(Scenario, CheckerAgreesWithTheIndependentSegmentTest) {
  for (const char* f : {"plane2d_two_quads.yaml", "box3d_four_spheres.yaml"}) {
    Scenario s = loadScenario(scenarioPath(f));
    if (s.dim() == 3) {
      Obstacle box;
      box.kind = Obstacle::Kind::kBox;
      box.min = Eigen::Vector3d(60, 10, 10);
      box.max = Eigen::Vector3d(80, 30, 50);
      s.obstacles.push_back(box);
    }
    ScenarioChecker c(s);
    Rng rng(3);
    int hits = 0;
    for (int i = 0; i < 20000; ++i) {
      JointVector a(s.dim()), b(s.dim());
      for (int k = 0; k < s.dim(); ++k) {
        a[k] = rng.uniform(s.problem.low[k], s.problem.high[k]);
        b[k] = a[k] + rng.uniform(-8, 8);
        b[k] = std::clamp(b[k], s.problem.low[k], s.problem.high[k]);
      }
      const bool ours = c.isMotionValid(a, b);
      hits += ours ? 0 : 1;
      ASSERT_EQ(ours, independentValid(s, a, b)) << f << ": " << a.transpose() << " -> " << b.transpose();
    }
    EXPECT_GT(hits, 500) << "the sample must contain colliding segments";
  }
}

TEST(Path, TruncateEndsOnTheGoalSphereAndShortcutNeverLengthens) {
  JointVector g(2), a(2), b(2), c(2);
  g << 5, 0;
  a << 0, 0;
  b << 10, 0;
  c << 10, 10;
  const auto t = truncateAtGoal({a, b, c}, g, 1.0);
  ASSERT_EQ(t.size(), 2u);
  EXPECT_NEAR((t.back() - g).norm(), 1.0, 1e-12);
  EXPECT_NEAR(t.back()[0], 4.0, 1e-12);
  // A chord through the ball between two outside points is cut too.
  JointVector p(2), q(2);
  p << 5, -3;
  q << 5, 3;
  EXPECT_NEAR(truncateAtGoal({p, q}, g, 1.0).back()[1], -1.0, 1e-12);

  const Scenario s = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  ScenarioChecker chk(s);
  Rng rng(1);
  RrtSettings rs;
  rs.step = s.step;
  for (int seed = 0; seed < 5; ++seed) {
    Rng r2(seed);
    const PlanResult r = planRrt(s.problem, chk, rs, r2, StopCondition::iterations(20000));
    ASSERT_TRUE(r.solved());
    const auto sc = shortcutPath(r.path, chk, 200, rng);
    EXPECT_LE(pathLength(sc), pathLength(r.path) + 1e-12);
    EXPECT_GE(pathLength(sc), s.optimum_cost - 1e-6);
    for (std::size_t i = 0; i + 1 < sc.size(); ++i) ASSERT_TRUE(independentValid(s, sc[i], sc[i + 1]));
  }
}

// A checker that counts its motion checks and records the edges it passed, to see that every edge of a
// greedy shortcut was checked as it stands.
class Recording final : public StateChecker {
 public:
  explicit Recording(const StateChecker& c) : c_(c) {}
  bool isValid(const JointVector& q) const override { return c_.isValid(q); }
  bool isMotionValid(const JointVector& a, const JointVector& b) const override {
    const bool ok = c_.isMotionValid(a, b);
    if (ok) passed_.emplace_back(a, b);
    return ok;
  }
  bool passed(const JointVector& a, const JointVector& b) const {
    for (const auto& [x, y] : passed_)
      if (x == a && y == b) return true;
    return false;
  }

 private:
  const StateChecker& c_;
  mutable std::vector<std::pair<JointVector, JointVector>> passed_;
};

TEST(Path, GreedyShortcutKeepsTheEndsNeverLengthensChecksEveryEdgeAndIsDeterministic) {
  const Scenario s = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  ScenarioChecker chk(s);
  RrtSettings rs;
  rs.step = s.step;
  int shortened = 0;
  for (int seed = 0; seed < 8; ++seed) {
    Rng r2(seed);
    const PlanResult r = planRrt(s.problem, chk, rs, r2, StopCondition::iterations(20000));
    ASSERT_TRUE(r.solved());
    const Recording rec(chk);
    std::uint64_t checks = 0;
    const auto g = shortcutPathGreedy(r.path, rec, &checks);
    ASSERT_GE(g.size(), 2u);
    EXPECT_EQ(g.front(), r.path.front());
    EXPECT_EQ(g.back(), r.path.back());
    EXPECT_LE(pathLength(g), pathLength(r.path) + 1e-12);
    EXPECT_GE(pathLength(g), s.optimum_cost - 1e-6);
    shortened += pathLength(g) < 0.9 * pathLength(r.path);
    // Every edge passed a check exactly as it stands, and passes an independent exact test.
    for (std::size_t i = 0; i + 1 < g.size(); ++i) {
      ASSERT_TRUE(rec.passed(g[i], g[i + 1])) << "seed " << seed << " edge " << i;
      ASSERT_TRUE(independentValid(s, g[i], g[i + 1])) << "seed " << seed << " edge " << i;
    }
    // Far fewer checks than vertices squared: logarithmic search per kept vertex.
    EXPECT_LT(checks, 4 * r.path.size() + 40);
    // The same input gives the same path (no randomness).
    const auto again = shortcutPathGreedy(r.path, chk);
    ASSERT_EQ(again.size(), g.size());
    for (std::size_t i = 0; i < g.size(); ++i) ASSERT_EQ(again[i], g[i]);
  }
  EXPECT_GE(shortened, 6) << "RRT paths should mostly lose more than a tenth of their length";
  // A straight free corridor collapses to one edge.
  std::vector<JointVector> line;
  for (int i = 0; i <= 10; ++i) {
    JointVector x(2);
    x << 0.5 + 0.02 * i, 0.5 + 0.001 * (i % 2);
    line.push_back(x);
  }
  const Scenario empty = parseScenario(std::string(kBase2d), "empty.yaml");
  ScenarioChecker free_chk(empty);
  const auto g = shortcutPathGreedy(line, free_chk);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g.front(), line.front());
  EXPECT_EQ(g.back(), line.back());
}

TEST(Path, TightenNeverLengthensKeepsEndsAndReachesTheTautPathAroundABox) {
  // Box [4,6]x[3,7] between (1,5) and (9,5): the shortest path runs over the corners (4,7) and (6,7),
  // 2 sqrt(13) + 2 long (computed here by hand, not by the planner).
  const Scenario s = parseScenario(std::string(kBase2d) + "obstacles:\n  - box: {min: [4, 3], max: [6, 7]}\n", "box.yaml");
  ScenarioChecker chk(s);
  const double optimum = 2.0 * std::sqrt(13.0) + 2.0;
  auto pt = [](double x, double y) {
    JointVector v(2);
    v << x, y;
    return v;
  };
  const std::vector<std::vector<JointVector>> starts = {
      {pt(1, 5), pt(1, 9), pt(9, 9), pt(9, 5)},
      {pt(1, 5), pt(2, 8), pt(5, 9.5), pt(7, 8.5), pt(8.5, 7), pt(9, 5)},
      {pt(1, 5), pt(3.5, 7.5), pt(6.5, 7.5), pt(9, 5)}};
  for (const auto& p0 : starts) {
    for (std::size_t i = 0; i + 1 < p0.size(); ++i) ASSERT_TRUE(independentValid(s, p0[i], p0[i + 1]));
    std::uint64_t checks = 0;
    const auto p = tightenPath(p0, chk, 40, &checks);
    ASSERT_GE(p.size(), 2u);
    EXPECT_EQ(p.front(), p0.front());
    EXPECT_EQ(p.back(), p0.back());
    for (std::size_t i = 0; i + 1 < p.size(); ++i)
      ASSERT_TRUE(independentValid(s, p[i], p[i + 1])) << "edge " << i;
    EXPECT_LE(pathLength(p), pathLength(p0));
    EXPECT_GE(pathLength(p), optimum - 1e-9);
    EXPECT_LE(pathLength(p), 1.002 * optimum) << pathLength(p);
    EXPECT_GT(checks, 0u);
  }
}

TEST(Path, TightenWrapsASphereCloseToItsGeodesic) {
  // Start and goal 4 from the centre of a radius-2 sphere, on opposite sides: the shortest path is the two
  // tangents plus the great-circle arc between the tangent points.
  const std::string text =
      "name: t\ndim: 3\nbounds: [[0, 10], [0, 10], [0, 10]]\nstart: [1, 5, 5]\ngoal: [9, 5, 5]\ngoal_radius: 0.5\n"
      "step: 0.5\nobstacles:\n  - sphere: {center: [5, 5, 5], radius: 2}\n";
  const Scenario s = parseScenario(text, "sphere.yaml");
  ScenarioChecker chk(s);
  const double d = 4.0, rad = 2.0;
  const double geodesic = 2.0 * std::sqrt(d * d - rad * rad) + rad * (kPi - 2.0 * std::acos(rad / d));
  std::vector<JointVector> p0(4, JointVector(3));
  p0[0] << 1, 5, 5;
  p0[1] << 1, 8, 6;
  p0[2] << 9, 8, 6;
  p0[3] << 9, 5, 5;
  const auto p = tightenPath(p0, chk, 40);
  for (std::size_t i = 0; i + 1 < p.size(); ++i) ASSERT_TRUE(independentValid(s, p[i], p[i + 1])) << "edge " << i;
  EXPECT_GE(pathLength(p), geodesic - 1e-9);
  EXPECT_LE(pathLength(p), 1.01 * geodesic) << pathLength(p) << " vs " << geodesic;
}

// ---- planners ----

struct Case {
  const char* file;
  int planner;  // 0 rrt, 1 rrt*, 2 improved
};

PlanResult run(const Scenario& s, int planner, std::uint64_t seed, std::uint64_t iterations, bool fixed_radius = false,
               bool use_grid = true) {
  ScenarioChecker chk(s);
  Rng rng(seed);
  const StopCondition stop = StopCondition::iterations(iterations);
  if (planner == 0) {
    RrtSettings st;
    st.step = s.step;
    return planRrt(s.problem, chk, st, rng, stop);
  }
  if (planner == 1) {
    RrtStarSettings st;
    st.step = s.step;
    st.use_grid = use_grid;
    if (fixed_radius) {
      st.radius_mode = RadiusMode::kFixed;
      st.fixed_radius = s.neighbor_radius;
    }
    return planRrtStar(s.problem, chk, st, rng, stop);
  }
  ImprovedRrtStarSettings st;
  st.step = s.step;
  st.use_grid = use_grid;
  if (fixed_radius) {
    st.radius_mode = RadiusMode::kFixed;
    st.fixed_radius = s.neighbor_radius;
  }
  return planImprovedRrtStar(s.problem, chk, st, rng, stop);
}

TEST(Planners, PathsAreValidOnBothScenariosForEveryPlannerAndSeed) {
  for (const char* f : {"plane2d_two_quads.yaml", "box3d_four_spheres.yaml"}) {
    const Scenario s = loadScenario(scenarioPath(f));
    for (int planner = 0; planner < 3; ++planner)
      for (std::uint64_t seed = 1; seed <= 4; ++seed) {
        SCOPED_TRACE(std::string(f) + " planner " + std::to_string(planner) + " seed " + std::to_string(seed));
        const PlanResult r = run(s, planner, seed, planner == 0 ? 50000 : 6000, seed % 2 == 0);
        expectValidPath(s, r);
        if (!std::isnan(s.optimum_cost)) { EXPECT_GE(r.cost, s.optimum_cost - 1e-3); }
        EXPECT_GT(r.motion_checks, 0u);
        EXPECT_GT(r.nodes, 1u);
        EXPECT_LE(r.iterations, planner == 0 ? 50000u : 6000u);
      }
  }
}

TEST(Planners, BestCostNeverRisesWithMoreIterations) {
  // The same seed with a larger budget continues the same run, so its best cost can only fall.
  const Scenario s = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  for (int planner = 1; planner < 3; ++planner) {
    double prev = std::numeric_limits<double>::infinity();
    for (std::uint64_t n : {1500u, 3000u, 6000u, 12000u}) {
      const PlanResult r = run(s, planner, 9, n);
      ASSERT_TRUE(r.solved()) << "planner " << planner << " n " << n;
      EXPECT_LE(r.cost, prev + 1e-12) << "planner " << planner << " n " << n;
      prev = r.cost;
    }
  }
}

TEST(Planners, ImprovedRrtStarConvergesTowardsTheKnownOptimum) {
  // Optimum from the scenario file (visibility graph), not from our code.
  const Scenario s = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    const PlanResult r = run(s, 2, seed, 20000);
    ASSERT_TRUE(r.solved());
    EXPECT_GE(r.cost, s.optimum_cost - 1e-3);
    EXPECT_LE(r.cost, 1.02 * s.optimum_cost) << "seed " << seed;
  }
}

TEST(Planners, PaperOrderingOfCostsHoldsOnAverage) {
  const Scenario s = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  double sum[3] = {0, 0, 0};
  for (std::uint64_t seed = 1; seed <= 6; ++seed)
    for (int p = 0; p < 3; ++p) {
      const PlanResult r = run(s, p, seed, p == 0 ? 50000 : 7000, true);
      ASSERT_TRUE(r.solved());
      sum[p] += r.cost;
    }
  EXPECT_LT(sum[1], sum[0]);
  EXPECT_LE(sum[2], sum[1]);
}

TEST(Planners, SameSeedSamePathDifferentSeedDifferentPath) {
  const Scenario s = loadScenario(scenarioPath("box3d_four_spheres.yaml"));
  for (int planner = 0; planner < 3; ++planner) {
    const PlanResult a = run(s, planner, 42, 3000), b = run(s, planner, 42, 3000), c = run(s, planner, 43, 3000);
    ASSERT_TRUE(a.solved());
    ASSERT_EQ(a.path.size(), b.path.size());
    for (std::size_t i = 0; i < a.path.size(); ++i) ASSERT_EQ(a.path[i], b.path[i]);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(a.motion_checks, b.motion_checks);
    EXPECT_NE(a.cost, c.cost);
  }
}

TEST(Planners, GridAndBruteForceSearchGiveEquallyValidResults) {
  const Scenario s = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  for (int planner = 1; planner < 3; ++planner) {
    const PlanResult g = run(s, planner, 5, 3000, true, true);
    const PlanResult b = run(s, planner, 5, 3000, true, false);
    expectValidPath(s, g);
    expectValidPath(s, b);
    // Same samples, same neighbour sets: the trees grow the same (up to tie order), so the costs agree.
    EXPECT_NEAR(g.cost, b.cost, 1e-6 * g.cost) << "planner " << planner;
  }
}

TEST(Planners, EnclosedGoalFailsCleanlyWithinTheBudget) {
  // Two walls and the bounds enclose the corner [7.5, 10]^2 holding the goal ball around (9, 9).
  const std::string text = std::string(kBase2d) +
         "obstacles:\n"
         "  - box: {min: [7, 7], max: [10, 7.5]}\n"
         "  - box: {min: [7, 7], max: [7.5, 10]}\n";
  const Scenario s = parseScenario(text, "enclosed.yaml");
  for (int planner = 0; planner < 3; ++planner) {
    const PlanResult r = run(s, planner, 1, 4000);
    EXPECT_EQ(r.status, Status::kTimeout) << "planner " << planner;
    EXPECT_TRUE(r.path.empty());
    EXPECT_EQ(r.iterations, 4000u);
    EXPECT_NE(r.message.find("no path"), std::string::npos);
    EXPECT_LT(r.first_solution_time_s, 0.0);
  }
}

TEST(Planners, StartOrGoalInCollisionIsReportedBeforePlanning) {
  const Scenario s0 = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  for (int which = 0; which < 2; ++which) {
    Scenario s = s0;
    JointVector inside(2);
    inside << 13, 13;  // inside the first quadrilateral
    (which == 0 ? s.problem.start : s.problem.goal) = inside;
    for (int planner = 0; planner < 3; ++planner) {
      const PlanResult r = run(s, planner, 1, 1000);
      EXPECT_EQ(r.status, Status::kInvalidInput);
      EXPECT_EQ(r.iterations, 0u);
      EXPECT_EQ(r.motion_checks, 0u);
      EXPECT_NE(r.message.find(which == 0 ? "start is in collision" : "goal is in collision"), std::string::npos)
          << r.message;
    }
  }
}

TEST(Planners, AllDimensionsTwoToSevenSolveAnOpenBoxWithACentralObstacle) {
  for (int dim = 2; dim <= 7; ++dim) {
    Scenario s;
    s.name = "box" + std::to_string(dim);
    s.problem.low = JointVector::Constant(dim, 0.0);
    s.problem.high = JointVector::Constant(dim, 10.0);
    s.problem.start = JointVector::Constant(dim, 1.0);
    s.problem.goal = JointVector::Constant(dim, 9.0);
    s.problem.goal_radius = 0.5;
    s.step = 1.0;
    Obstacle o;
    o.kind = Obstacle::Kind::kSphere;
    o.center = JointVector::Constant(dim, 5.0);
    o.radius = 3.0;
    s.obstacles.push_back(o);
    for (int planner = 0; planner < 3; ++planner) {
      SCOPED_TRACE("dim " + std::to_string(dim) + " planner " + std::to_string(planner));
      expectValidPath(s, run(s, planner, 7, planner == 0 ? 100000 : 3000));
    }
  }
}

TEST(Planners, StopConditionCancelStopsWithCancelledStatus) {
  const Scenario s = parseScenario(std::string(kBase2d) + "obstacles:\n  - box: {min: [7, 7], max: [10, 7.5]}\n"
                                   "  - box: {min: [7, 7], max: [7.5, 10]}\n", "enclosed.yaml");
  ScenarioChecker chk(s);
  Rng rng(1);
  StopCondition stop;
  int polls = 0;
  stop.cancel = [&]() { return ++polls >= 3; };
  ImprovedRrtStarSettings st;
  st.step = s.step;
  const PlanResult r = planImprovedRrtStar(s.problem, chk, st, rng, stop);
  EXPECT_EQ(r.status, Status::kCancelled);
  EXPECT_LT(r.iterations, 1000u);
}

TEST(Planners, ConnectPhaseFindsValidFirstPathsOnEveryScenario) {
  // The plain RRT-Connect phase alone (stop at the first path, no shortcut or tightening): its tree edges
  // re-validate.
  std::vector<Scenario> scenarios = {loadScenario(scenarioPath("plane2d_two_quads.yaml")),
                                     loadScenario(scenarioPath("box3d_four_spheres.yaml"))};
  for (int dim = 4; dim <= 7; dim += 3) {
    Scenario s = parseScenario(std::string(kBase2d), "base.yaml");
    s.problem.low = JointVector::Constant(dim, 0.0);
    s.problem.high = JointVector::Constant(dim, 10.0);
    s.problem.start = JointVector::Constant(dim, 1.0);
    s.problem.goal = JointVector::Constant(dim, 9.0);
    Obstacle o;
    o.kind = Obstacle::Kind::kSphere;
    o.center = JointVector::Constant(dim, 5.0);
    o.radius = 3.0;
    s.obstacles = {o};
    scenarios.push_back(s);
  }
  for (const Scenario& s : scenarios) {
    ScenarioChecker chk(s);
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      SCOPED_TRACE(s.name + " dim " + std::to_string(s.dim()) + " seed " + std::to_string(seed));
      ImprovedRrtStarSettings st;
      st.step = s.step;
      st.shortcut = false;
      st.tighten = false;
      st.stop_at_first = true;
      Rng rng(seed);
      const PlanResult r = planImprovedRrtStar(s.problem, chk, st, rng, StopCondition::iterations(20000));
      expectValidPath(s, r);
      EXPECT_EQ(r.cost_history.size(), 1u);
      // RRT-Connect's path is at least as long as the best known path, usually longer (no rewiring).
      if (!std::isnan(s.optimum_cost)) {
        EXPECT_GE(r.cost, s.optimum_cost - 1e-3);
      }
    }
  }
}

TEST(Planners, BridgesTakeAFreeStraightEdgeAtOnceAndOtherwiseAShortDetourInTheFirstBatch) {
  ImprovedRrtStarSettings st;
  st.step = 0.5;
  st.shortcut = false;
  st.tighten = false;
  st.stop_at_first = true;
  // Nothing in the way: the straight edge is the first (and optimal) path, at the first iteration.
  const Scenario open = parseScenario(std::string(kBase2d), "open.yaml");
  const double straight = (open.problem.goal - open.problem.start).norm() - open.problem.goal_radius;
  {
    ScenarioChecker chk(open);
    Rng rng(1);
    const PlanResult r = planImprovedRrtStar(open.problem, chk, st, rng, StopCondition::iterations(5000));
    expectValidPath(open, r);
    EXPECT_EQ(r.first_solution_iteration, 1u);
    EXPECT_EQ(r.path.size(), 2u);
    EXPECT_NEAR(r.cost, straight, 1e-9);
    ImprovedRrtStarSettings off = st;
    off.bridge = false;
    Rng rng2(1);
    const PlanResult c = planImprovedRrtStar(open.problem, chk, off, rng2, StopCondition::iterations(5000));
    expectValidPath(open, c);
    EXPECT_GT(c.cost, straight + 1e-6);  // RRT-Connect's first step heads for a random sample
  }
  // A disc on the straight line: detours through the first batch's states (drawn within 1.2 x the
  // straight distance, cheapest first) clear it; the first batch ends at iteration 17.
  const Scenario disc = parseScenario(std::string(kBase2d) + "obstacles:\n  - sphere: {center: [5, 5], radius: 1}\n",
                                      "disc.yaml");
  ScenarioChecker chk(disc);
  const double cmin = (disc.problem.goal - disc.problem.start).norm();
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    Rng rng(seed);
    const PlanResult r = planImprovedRrtStar(disc.problem, chk, st, rng, StopCondition::iterations(5000));
    expectValidPath(disc, r);
    EXPECT_LE(r.first_solution_iteration, 17u);
    EXPECT_LE(r.first_solution_cost, 1.2 * cmin);
  }
}

TEST(Planners, HandOverFromTheConnectPhaseOnlyLowersTheCost) {
  // Same seed: the run with a larger budget continues the one that stopped at its first path, so the
  // first-path cost is the same and, after the trees are rewired and RRT* takes over, the cost only falls.
  const Scenario s = loadScenario(scenarioPath("box3d_four_spheres.yaml"));
  ScenarioChecker chk(s);
  for (std::uint64_t seed = 1; seed <= 5; ++seed) {
    ImprovedRrtStarSettings st;
    st.step = s.step;
    Rng r1(seed), r2(seed);
    ImprovedRrtStarSettings first = st;
    first.stop_at_first = true;
    const PlanResult a = planImprovedRrtStar(s.problem, chk, first, r1, StopCondition::iterations(20000));
    const PlanResult b = planImprovedRrtStar(s.problem, chk, st, r2, StopCondition::iterations(3000));
    expectValidPath(s, a);
    expectValidPath(s, b);
    EXPECT_EQ(a.first_solution_iteration, b.first_solution_iteration);
    EXPECT_DOUBLE_EQ(a.first_solution_cost, b.first_solution_cost);
    EXPECT_LE(b.cost, a.cost) << "seed " << seed;
    EXPECT_GT(b.nodes, a.nodes);
  }
}

TEST(Planners, EveryAblationSettingProducesValidPathsAndNeverRisingCosts) {
  struct Variant {
    const char* name;
    void (*apply)(ImprovedRrtStarSettings&);
  };
  const Variant variants[] = {
      {"full", [](ImprovedRrtStarSettings&) {}},
      {"-grid", [](ImprovedRrtStarSettings& v) { v.use_grid = false; }},
      {"-connect", [](ImprovedRrtStarSettings& v) { v.connect_first = false; }},
      {"-bridge", [](ImprovedRrtStarSettings& v) { v.bridge = false; }},
      {"-informed", [](ImprovedRrtStarSettings& v) { v.informed = false; }},
      {"-lazy", [](ImprovedRrtStarSettings& v) { v.lazy = false; }},
      {"-shortcut", [](ImprovedRrtStarSettings& v) { v.shortcut = false; }},
      {"-prune", [](ImprovedRrtStarSettings& v) { v.prune = false; }},
      {"+seed", [](ImprovedRrtStarSettings& v) { v.seed_trees = true; }},
      {"-tighten", [](ImprovedRrtStarSettings& v) { v.tighten = false; }},
      {"plain", [](ImprovedRrtStarSettings& v) {
         v.informed = v.shortcut = v.connect_first = v.bridge = v.prune = v.tighten = false;
       }},
      {"fixed radius", [](ImprovedRrtStarSettings& v) { v.radius_mode = RadiusMode::kFixed; }},
  };
  for (const char* f : {"plane2d_two_quads.yaml", "box3d_four_spheres.yaml"}) {
    const Scenario s = loadScenario(scenarioPath(f));
    ScenarioChecker chk(s);
    for (const Variant& v : variants)
      for (std::uint64_t seed = 1; seed <= 3; ++seed) {
        SCOPED_TRACE(std::string(f) + " " + v.name + " seed " + std::to_string(seed));
        ImprovedRrtStarSettings st;
        st.step = s.step;
        st.fixed_radius = s.neighbor_radius;
        v.apply(st);
        Rng rng(seed);
        const PlanResult r = planImprovedRrtStar(s.problem, chk, st, rng, StopCondition::iterations(4000));
        expectValidPath(s, r);
        if (!std::isnan(s.optimum_cost)) { EXPECT_GE(r.cost, s.optimum_cost - 1e-3); }
        EXPECT_LE(r.cost, r.first_solution_cost);
      }
  }
}

TEST(Planners, OneErrorRuleBadSettingsAndProblemsComeBackAsInvalidInputNamingTheField) {
  // Every planner, through its own entry point and through plan(): a status with the reason, no exception.
  const Scenario s = loadScenario(scenarioPath("plane2d_two_quads.yaml"));
  ScenarioChecker chk(s);
  auto expectRefused = [](const PlanResult& r, const std::string& part, const std::string& what) {
    EXPECT_EQ(r.status, Status::kInvalidInput) << what;
    EXPECT_NE(r.message.find(part), std::string::npos) << what << ": " << r.message;
    EXPECT_TRUE(r.path.empty()) << what;
    EXPECT_EQ(r.iterations, 0u) << what;
  };
  const auto stop = StopCondition::iterations(10);
  auto refused = [&](auto planner, const auto& settings, const std::string& part, const std::string& what) {
    Rng rng(1);
    PlanResult r;
    EXPECT_NO_THROW(r = planner(s.problem, chk, settings, rng, stop)) << what;
    expectRefused(r, part, what);
  };
  RrtSettings rrt;
  rrt.step = -1;
  refused(planRrt, rrt, "step = -1", "RRT step");
  RrtStarSettings star;
  star.step = -1;
  refused(planRrtStar, star, "step = -1", "RRT* step");
  ImprovedRrtStarSettings improved;
  improved.tighten_sweeps = 0;
  refused(planImprovedRrtStar, improved, "tighten_sweeps", "improved RRT* tighten_sweeps");
  PlanProblem bad = s.problem;
  bad.goal = JointVector::Zero(3);  // one value too many
  PlanProblem nan = s.problem;
  nan.start[0] = std::numeric_limits<double>::quiet_NaN();
  for (const PlannerKind kind : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kImprovedRrtStar}) {
    PlannerSettings st;
    st.step = s.step;
    Rng rng(1);
    PlanResult r;
    EXPECT_NO_THROW(r = plan(kind, bad, chk, st, rng, stop));
    expectRefused(r, "goal has 3", std::string(toString(kind)) + " goal size");
    EXPECT_NO_THROW(r = plan(kind, nan, chk, st, rng, stop));
    expectRefused(r, "not finite", std::string(toString(kind)) + " NaN start");
  }
}

}  // namespace
}  // namespace naograsp::planning
