#pragma once
/// \file OMPL's planners (RRT, RRTstar in its k-nearest and radius modes, RRTConnect, InformedRRTstar,
/// BITstar) on one of our scenarios with our StateChecker as OMPL's state validity checker and motion
/// validator, so they face exactly the problem ours do. Costs are measured the way ours are (length to the
/// first point in the goal ball). Compiled to a stub when OMPL is absent (NAOGRASP_HAVE_OMPL == 0).

#include <string>
#include <vector>

#include "naograsp/planning/planner.hpp"
#include "naograsp/planning/scenario.hpp"

namespace naograsp::peers {

/// True if this build has OMPL.
bool haveOmpl();
/// The OMPL planners run beside ours, as labels: "OMPL RRT", "OMPL RRTstar", "OMPL RRTstar(radius)",
/// "OMPL RRTConnect", "OMPL InformedRRTstar", "OMPL BITstar". Empty without OMPL.
std::vector<std::string> omplPlannerLabels();
/// Sets OMPL's global seed once (OMPL has no per-run seed; later runs are deterministic given the order).
void seedOmpl(std::uint64_t seed);
/// Runs one OMPL planner (by label) until `stop` (iterations counted as termination-condition polls, or
/// time). Fills status, path, cost, time, first-solution time and cost, cost history (from OMPL's
/// intermediate-solution callback), check counts and iterations (where OMPL reports them).
planning::PlanResult runOmplPlanner(const std::string& label, const planning::Scenario& scenario,
                                    const planning::StateChecker& checker, const planning::StopCondition& stop);

}  // namespace naograsp::peers
