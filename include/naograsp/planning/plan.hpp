#pragma once
/// \file The one planner seam: which of the paper's three planners, its name, and one call that runs it.
/// The grasp run, `naograsp plan` and `naograsp bench` all go through `plan()`.
///
///   const auto kind = planning::parsePlannerKind("irrtstar", "planner.name");
///   planning::PlannerSettings s;
///   s.step = 0.02;
///   Rng rng(1);
///   const auto r = planning::plan(kind, problem, checker, s, rng, planning::StopCondition::iterations(3000));

#include <string>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/planning/planner.hpp"

namespace naograsp::planning {

/// The paper's planners.
enum class PlannerKind { kRrt, kRrtStar, kImprovedRrtStar };
inline constexpr EnumName<PlannerKind> kPlannerKindNames[] = {{PlannerKind::kRrt, "rrt"}, {PlannerKind::kRrtStar, "rrtstar"}, {PlannerKind::kImprovedRrtStar, "irrtstar"}};
constexpr const auto& enumNames(PlannerKind) { return kPlannerKindNames; }

/// "rrt", "rrtstar", "irrtstar" (the names configs and options use).
const char* toString(PlannerKind kind);
/// "RRT", "RRT*", "improved RRT*" (report labels).
const char* label(PlannerKind kind);
/// Parses rrt | rrtstar | irrtstar. Throws ConfigError "<what> = '<text>' (must be rrt, rrtstar or irrtstar)".
PlannerKind parsePlannerKind(const std::string& text, const std::string& what);

/// Settings for any of the three: the improved RRT*'s, a superset. RRT uses step, goal_bias and
/// record_trees; RRT* everything of RrtStarSettings.
using PlannerSettings = ImprovedRrtStarSettings;

/// Runs planner `kind` on `problem` with `checker`.
PlanResult plan(PlannerKind kind, const PlanProblem& problem, const StateChecker& checker,
                const PlannerSettings& settings, Rng& rng, const StopCondition& stop);

}  // namespace naograsp::planning
