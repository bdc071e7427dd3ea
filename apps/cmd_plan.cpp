// naograsp plan: one planning run on a scenario; writes the path (CSV), the result (JSON) and a drawing.
#include <cmath>
#include <iostream>

#include "app_common.hpp"
#include "naograsp/core/output_set.hpp"
#include "app_plan_common.hpp"
#include "naograsp/workflow/scenario_checker.hpp"
#include "naograsp/core/atomic_file.hpp"

namespace naograsp::app {

namespace {

struct PlanArgs {
  std::string scenario;
  std::string planner = "irrtstar";
  std::uint64_t seed = 1;
  long long iterations = -1;
  double time_s = -1.0;
  std::string out;
  bool json = false;
  bool fixed_radius = false;
  bool no_informed = false;
  bool no_lazy = false;
  bool no_shortcut = false;
  bool no_grid = false;
  bool no_connect = false;
  bool no_bridge = false;
  bool no_prune = false;
  bool seed_trees = false;
  bool no_tighten = false;
};

}  // namespace

void register_plan(CLI::App& root) {
  auto a = std::make_shared<PlanArgs>();
  CLI::App* sub = root.add_subcommand("plan", "Plan a path on a scenario with RRT, RRT* or the improved RRT*");
  sub->add_option("--scenario", a->scenario, "scenario YAML (see tests/data/scenarios)")->required();
  sub->add_option("--planner", a->planner, "rrt | rrtstar | irrtstar")->capture_default_str();
  // Checked by CLI11 before the sentinels below are read: "-1" given on the command line is refused.
  sub->add_option("--seed", a->seed, "random seed")->capture_default_str()->check(nonNegativeNumber());
  sub->add_option("--iterations", a->iterations, "iteration budget (default: the scenario's)")
      ->check(positiveNumber());
  sub->add_option("--time-s", a->time_s, "time budget in seconds (instead of iterations)")->check(positiveNumber());
  sub->add_option("--out", a->out, "output folder: path.csv, result.json, plan.png, config.json")->required();
  sub->add_flag("--json", a->json, "print the result as JSON on stdout");
  sub->add_flag("--fixed-radius", a->fixed_radius, "RRT*: the scenario's neighbor_radius instead of Karaman-Frazzoli");
  sub->add_flag("--no-informed", a->no_informed, "improved RRT*: uniform sampling after the first path");
  sub->add_flag("--no-lazy", a->no_lazy, "RRT*: check every neighbour edge (no lazy parent choice)");
  sub->add_flag("--no-shortcut", a->no_shortcut, "improved RRT*: no path shortcutting");
  sub->add_flag("--no-grid", a->no_grid, "RRT*: brute-force neighbour search (for comparison)");
  sub->add_flag("--no-connect", a->no_connect, "improved RRT*: RRT* insertion from the start (no plain connect phase)");
  sub->add_flag("--no-bridge", a->no_bridge,
                "improved RRT*: no direct bridges (start-goal edge, informed states) before the first path");
  sub->add_flag("--no-prune", a->no_prune, "improved RRT*: keep states that cannot beat the best cost");
  sub->add_flag("--seed-trees", a->seed_trees, "improved RRT*: feed improved paths back into the start tree");
  sub->add_flag("--no-tighten", a->no_tighten, "improved RRT*: no corner-cutting tightening of improved paths");
  describeCommand(sub,
                  {{"naograsp plan --scenario tests/data/scenarios/plane2d_two_quads.yaml --planner irrtstar --out plan_out",
                    "improved RRT* on a 2-D scenario; path.csv, result.json, plan.png and config.json in plan_out/"}},
                  {kExitOk, kExitFailure, kExitBadInput, kExitNoPath, kExitInterrupted});
  setCommand(sub, "plan", [a]() {
    const planning::PlannerKind p = planning::parsePlannerKind(a->planner, "--planner");
    if (a->iterations != -1 && a->iterations <= 0) badOption("--iterations", "must be > 0");
    if (a->time_s != -1.0 && !(a->time_s > 0.0 && std::isfinite(a->time_s))) badOption("--time-s", "must be > 0");
    if (a->iterations > 0 && a->time_s > 0) badOption("--time-s", "give either --iterations or --time-s, not both");
    requireOutputsSafe({{"--scenario", a->scenario}}, {}, {{"--out", a->out}});
    const planning::Scenario s = planning::loadScenario(a->scenario);
    const auto checker = workflow::makeScenarioChecker(s);
    checker->setCancel([] { return g_stop_requested.load(); });
    planning::StopCondition stop;
    if (a->time_s > 0) stop.max_time_s = a->time_s;
    else stop.max_iterations = a->iterations > 0 ? static_cast<std::uint64_t>(a->iterations) : s.iterations;
    OutputFolder folder(a->out, "plan");
    installStopHandlers();
    stop.cancel = []() { return g_stop_requested.load(); };
    PlanOptions o;
    o.fixed_radius = a->fixed_radius;
    o.informed = !a->no_informed;
    o.lazy = !a->no_lazy;
    o.shortcut = !a->no_shortcut;
    o.grid = !a->no_grid;
    o.connect_first = !a->no_connect;
    o.bridge = !a->no_bridge;
    o.prune = !a->no_prune;
    o.seed_trees = a->seed_trees;
    o.tighten = !a->no_tighten;
    o.record_trees = true;
    Rng rng(a->seed);
    const planning::PlanResult r = planning::plan(p, s.problem, *checker, scenarioPlannerSettings(s, o), rng, stop);
    if (r.status == Status::kInvalidInput) throw CommandError(kExitBadInput, a->scenario + ": " + r.message);

    nlohmann::json cfg = {{"scenario", a->scenario}, {"planner", a->planner}, {"seed", a->seed},
                          {"step", s.step}, {"radius", enumName(a->fixed_radius ? planning::RadiusMode::kFixed : planning::RadiusMode::kKaramanFrazzoli)},
                          {"neighbor_radius", s.neighbor_radius}, {"informed", o.informed}, {"lazy", o.lazy},
                          {"shortcut", o.shortcut}, {"grid", o.grid},
                          {"connect_first", o.connect_first}, {"bridge", o.bridge}, {"prune", o.prune}, {"seed_trees", o.seed_trees},
                          {"tighten", o.tighten}};
    if (a->time_s > 0) cfg["time_s"] = a->time_s;
    else cfg["iterations"] = stop.max_iterations;
    nlohmann::json j = resultJson(r);
    j["scenario"] = s.name;
    j["planner"] = planning::label(p);
    j["seed"] = a->seed;
    if (std::isfinite(s.optimum_cost)) j["optimum_cost"] = s.optimum_cost;
    writeFileAtomic(folder.path("config.json"), jsonText(cfg));
    writeFileAtomic(folder.path("result.json"), jsonText(j));
    if (r.solved()) writeFileAtomic(folder.path("path.csv"), pathCsv(s, r));
    drawPlanPng(folder.path("plan.png"), s, r);
    if (a->json) {
      printJson(j);
    } else {
      if (r.solved())
        std::cout << planning::label(p) << " on " << s.name << ": cost " << r.cost << ", " << r.path.size()
                  << " points, " << r.iterations << " iterations, " << r.nodes << " nodes, first path after "
                  << r.first_solution_time_s * 1e3 << " ms, total " << r.time_s * 1e3 << " ms\n";
      else
        std::cout << planning::label(p) << " on " << s.name << ": " << r.message << "\n";
      note("wrote " + a->out + "/{result.json,config.json,plan.png" + (r.solved() ? ",path.csv" : "") + "}");
    }
    // Published after stdout took the results (if it cannot, nothing is); the whole set replaces the
    // previous one: no stale path.csv beside a no-path result.
    requireStdoutWritten();
    folder.commit();
    // SIGINT/SIGTERM: the planner stopped at its next poll; what it had (best path, trees) is written above.
    if (g_stop_requested)
      throw CommandError(kExitInterrupted, "interrupted after " + std::to_string(r.iterations) + " iterations; wrote " +
                                               a->out + (r.solved() ? " with the best path so far" : " (no path yet)"));
    return r.solved() ? static_cast<int>(kExitOk) : static_cast<int>(kExitNoPath);
  });
}

}  // namespace naograsp::app
