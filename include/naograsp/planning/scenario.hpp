#pragma once
/// \file Planning scenarios (the YAML format of ../shared/scenarios/README.md): point robots in R^n among
/// convex polygons (2-D), spheres and boxes, plus robot scenarios (`robot: nao_right_arm`) whose states
/// are joint angles and whose obstacles are 3-D boxes/spheres in the torso frame (the app builds their
/// checker from the arm's kinematics). ScenarioChecker is the exact point-robot validity checker.

#include <limits>
#include <string>
#include <vector>

#include "naograsp/core/types.hpp"
#include "naograsp/planning/planner.hpp"
#include "naograsp/planning/state_checker.hpp"

namespace naograsp::planning {

/// One closed obstacle.
struct Obstacle {
  /// Obstacle shape.
  enum class Kind { kPolygon, kSphere, kBox };
  Kind kind = Kind::kSphere;
  std::vector<Eigen::Vector2d> polygon;  ///< kPolygon: convex, counter-clockwise after loading (2-D only).
  JointVector center;                    ///< kSphere: centre.
  double radius = 0.0;                   ///< kSphere: radius (> 0).
  JointVector min;                       ///< kBox: lower corner.
  JointVector max;                       ///< kBox: upper corner.
};

/// A benchmark problem as loaded from YAML.
struct Scenario {
  std::string name;                 ///< Label for reports.
  std::string source;               ///< File it came from.
  PlanProblem problem;              ///< Bounds, start, goal ball.
  double step = 1.0;                ///< Maximum extension length.
  double neighbor_radius = 1.0;     ///< The paper's fixed rewiring radius.
  double check_resolution = 0.0;    ///< Discrete check spacing (robot scenarios use it; point robots are exact).
  int iterations = 1000;            ///< The paper's iteration budget.
  std::vector<Obstacle> obstacles;  ///< In state space (point robot) or torso frame (robot scenario), m.
  double optimum_cost = std::numeric_limits<double>::quiet_NaN();         ///< reference.optimum_cost if given.
  double straight_line_bound = std::numeric_limits<double>::quiet_NaN();  ///< reference.straight_line_bound.
  std::string robot;                ///< Empty for a point robot; "nao_right_arm" for the arm in joint space.
  double link_radius_m = 0.03;      ///< Robot scenarios: capsule radius of the arm links.
  JointVector torso_min;            ///< Robot scenarios: the torso as a box in the torso frame (m).
  JointVector torso_max;

  /// State-space dimension.
  int dim() const { return problem.dim(); }
};

/// Loads and validates a scenario. Throws IoError if unreadable, ConfigError "file: key reason" for
/// unknown keys, wrong dimensions, non-convex polygons, start/goal outside the bounds, bad values.
Scenario loadScenario(const std::string& path);
/// Parses scenario YAML text; `source` names it in messages.
Scenario parseScenario(const std::string& text, const std::string& source);

/// Exact validity for a point robot: inside the bounds and outside every (closed) obstacle; motions by
/// exact segment tests (separating axes for polygons, segment-point distance for spheres, slabs for
/// boxes). Stateless, so thread-safe.
class ScenarioChecker : public StateChecker {
 public:
  /// Throws ConfigError if the scenario is a robot scenario (it needs the robot's own checker).
  explicit ScenarioChecker(const Scenario& scenario);
  bool isValid(const JointVector& q) const override;
  bool isMotionValid(const JointVector& a, const JointVector& b) const override;
  /// Segment tests are exact.
  bool exactMotions() const override { return true; }

 private:
  PlanProblem problem_;
  std::vector<Obstacle> obstacles_;
};

/// Exact closed tests, shared with the arm checker: segment [a, b] meets the sphere / box / polygon.
bool segmentHitsSphere(const JointVector& a, const JointVector& b, const JointVector& c, double r);
/// Slab test against the closed axis-aligned box [lo, hi].
bool segmentHitsBox(const JointVector& a, const JointVector& b, const JointVector& lo, const JointVector& hi);
/// Separating-axis test against a convex counter-clockwise polygon (2-D states).
bool segmentHitsPolygon(const JointVector& a, const JointVector& b, const std::vector<Eigen::Vector2d>& poly);

}  // namespace naograsp::planning
