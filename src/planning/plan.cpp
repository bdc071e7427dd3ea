#include "naograsp/planning/plan.hpp"

namespace naograsp::planning {

const char* toString(PlannerKind kind) { return enumName(kind); }

const char* label(PlannerKind kind) {
  switch (kind) {
    case PlannerKind::kRrt: return "RRT";
    case PlannerKind::kRrtStar: return "RRT*";
    case PlannerKind::kImprovedRrtStar: return "improved RRT*";
  }
  return "?";
}

PlannerKind parsePlannerKind(const std::string& text, const std::string& what) {
  return parseEnum<PlannerKind>(text, what);
}

PlanResult plan(PlannerKind kind, const PlanProblem& problem, const StateChecker& checker,
                const PlannerSettings& settings, Rng& rng, const StopCondition& stop) {
  switch (kind) {
    case PlannerKind::kRrt: {
      RrtSettings s;
      s.step = settings.step;
      s.goal_bias = settings.goal_bias;
      s.record_trees = settings.record_trees;
      return planRrt(problem, checker, s, rng, stop);
    }
    case PlannerKind::kRrtStar: return planRrtStar(problem, checker, settings, rng, stop);
    case PlannerKind::kImprovedRrtStar: return planImprovedRrtStar(problem, checker, settings, rng, stop);
  }
  return {};
}

}  // namespace naograsp::planning
