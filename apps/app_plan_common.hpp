#pragma once
/// \file App-side helpers for `naograsp plan` and `naograsp bench planners`: choosing a planner, building
/// the scenario's checker, result JSON/CSV, and the drawings (scene with trees and path like the paper's
/// Fig. 4.1/4.3; cost-vs-time curves like Fig. 4.2/4.4).

#include <nlohmann/json.hpp>

#include <memory>
#include <string>
#include <vector>

#include "naograsp/planning/plan.hpp"
#include "naograsp/planning/scenario.hpp"

namespace naograsp::app {

/// Knobs exposed on the command line (the improved RRT*'s options are measured by switching them).
struct PlanOptions {
  bool fixed_radius = false;  ///< Use the scenario's neighbor_radius instead of the Karaman-Frazzoli rule.
  bool informed = true;       ///< Improved RRT*: informed sampling after the first path.
  bool lazy = true;           ///< RRT*s: lazy parent checks.
  bool shortcut = true;       ///< Improved RRT*: shortcut each improved path.
  bool grid = true;           ///< RRT*s: grid neighbour search (false = brute force).
  bool connect_first = true;  ///< Improved RRT*: plain RRT-Connect growth until the first path.
  bool bridge = true;         ///< Improved RRT*: direct bridges (start-goal edge, informed states) before the first path.
  bool prune = true;          ///< Improved RRT*: drop states that cannot beat the best cost.
  bool seed_trees = false;    ///< Improved RRT*: feed improved paths back into the start tree.
  bool tighten = true;        ///< Improved RRT*: corner-cutting tightening of each improved path.
  bool record_trees = false;  ///< Copy the trees into the result (drawings).
};

/// The planner settings for `scenario` (its step and neighbour radius) with the command-line knobs.
planning::PlannerSettings scenarioPlannerSettings(const planning::Scenario& scenario, const PlanOptions& options);

/// Result as JSON (status, cost, path, statistics, cost history).
nlohmann::json resultJson(const planning::PlanResult& r);
/// The path as CSV text: header q0..q{n-1}, one state a line (and hand x,y,z for arm scenarios).
std::string pathCsv(const planning::Scenario& scenario, const planning::PlanResult& r);

/// Draws obstacles, the tree(s) and the path: 2-D directly; 3-D as XY, XZ and YZ projections; arm
/// scenarios as joint-plane projections plus the hand path among the boxes (XZ and XY). Written atomically.
void drawPlanPng(const std::string& path, const planning::Scenario& scenario, const planning::PlanResult& r);

/// One curve of the cost-vs-time plot.
struct CostCurve {
  std::string label;
  std::vector<double> time_s;  ///< Increasing.
  std::vector<double> cost;    ///< Same length; infinity where no path yet.
  double success = -1.0;       ///< Share of runs that found a path (shown in the legend when >= 0).
};
/// Cost against log time, one coloured curve per planner, with an optional reference line (labelled
/// `reference_label`), round ticks, axis labels with units and a legend sized to fit. Atomic write.
void drawCostPng(const std::string& path, const std::string& title, const std::vector<CostCurve>& curves,
                 double reference_cost, const std::string& reference_label = "reference");

}  // namespace naograsp::app
