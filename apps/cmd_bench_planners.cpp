// naograsp bench planners: Tables 4.1-4.3 of the paper on a scenario, with OMPL's planners on the same
// problem and checker in the same run; median time to first solution, cost at time checkpoints, time to a
// target cost, a cost-vs-time plot (Fig. 4.2 / 4.4), and the goals as measured ratios.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <limits>

#include "app_common.hpp"
#include "app_plan_common.hpp"
#include "naograsp/workflow/scenario_checker.hpp"
#include "naograsp/core/memory.hpp"
#include "naograsp/peers/ompl_runner.hpp"
#include "naograsp/core/atomic_file.hpp"

namespace naograsp::app {

namespace {

struct BenchArgs {
  std::string scenario;
  int runs = 50;
  double time_s = 1.0;
  long long iterations = -1;
  std::uint64_t seed = 1;
  std::string out;
  bool json = false;
  bool no_ompl = false;
  bool ablations = false;
  bool fixed_radius = false;
  std::vector<std::string> only;
};

struct Entry {
  std::string label;
  bool ours = true;
  planning::PlannerKind planner = planning::PlannerKind::kRrt;
  PlanOptions options;
  std::vector<planning::PlanResult> runs;
};

constexpr double kInf = std::numeric_limits<double>::infinity();

double median(std::vector<double> v) {
  if (v.empty()) return kInf;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

nlohmann::json num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

std::string fmt(double v, const char* f = "%.3f") {
  if (!std::isfinite(v)) return "-";
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

}  // namespace

void register_bench_planners(CLI::App& root) {
  auto a = std::make_shared<BenchArgs>();
  CLI::App* sub = benchGroup(root).add_subcommand(
      "planners", "RRT, RRT*, improved RRT* and OMPL's planners on one scenario (paper Tables 4.1-4.3)");
  sub->add_option("--scenario", a->scenario, "scenario YAML")->required();
  sub->add_option("--runs", a->runs, "runs per planner (seeds seed, seed+1, ...)")->capture_default_str();
  sub->add_option("--time-s", a->time_s, "time budget per run (s)")->capture_default_str();
  sub->add_option("--iterations", a->iterations,
                  "iteration budget per run instead (OMPL: termination-condition polls); time stays a cap");
  sub->add_option("--seed", a->seed, "first seed")->capture_default_str();
  sub->add_option("--out", a->out, "folder for bench.json and cost_vs_time.png (default bench-<scenario name>)");
  sub->add_flag("--json", a->json, "print the summary as JSON on stdout");
  sub->add_flag("--no-ompl", a->no_ompl, "only our planners");
  sub->add_flag("--ablations", a->ablations,
                "also the improved RRT* with each option switched in turn (-grid -connect -informed -lazy -shortcut -prune -tighten +seed, and all off), and RRT* without grid");
  sub->add_flag("--fixed-radius", a->fixed_radius, "our RRT*s use the scenario's fixed neighbor_radius");
  sub->add_option("--planners", a->only,
                  "run only these planners (labels as in the table, comma-separated, e.g. "
                  "\"improved RRT*,OMPL RRTConnect\")")
      ->delimiter(',');
  setCommand(sub, "bench planners", [a]() {
    if (a->runs <= 0) badOption("--runs", "must be > 0");
    if (!(a->time_s > 0.0 && std::isfinite(a->time_s))) badOption("--time-s", "must be > 0");
    if (a->iterations != -1 && a->iterations <= 0) badOption("--iterations", "must be > 0");
    const planning::Scenario s = planning::loadScenario(a->scenario);
    const auto checker = workflow::makeScenarioChecker(s);
    const std::string out = a->out.empty() ? "bench-" + s.name : a->out;
    installStopHandlers();

    std::vector<Entry> entries;
    PlanOptions base;
    base.fixed_radius = a->fixed_radius;
    entries.push_back({"RRT", true, planning::PlannerKind::kRrt, base, {}});
    entries.push_back({"RRT*", true, planning::PlannerKind::kRrtStar, base, {}});
    entries.push_back({"improved RRT*", true, planning::PlannerKind::kImprovedRrtStar, base, {}});
    if (a->ablations) {
      // The improved RRT* with each of its options off in turn (and RRT* without the grid).
      PlanOptions o = base;
      o.grid = false;
      entries.push_back({"RRT* (no grid)", true, planning::PlannerKind::kRrtStar, o, {}});
      struct Off {
        const char* label;
        bool PlanOptions::*flag;
      };
      for (const Off& off : {Off{"improved RRT* -grid", &PlanOptions::grid},
                             Off{"improved RRT* -connect", &PlanOptions::connect_first},
                             Off{"improved RRT* -informed", &PlanOptions::informed},
                             Off{"improved RRT* -lazy", &PlanOptions::lazy},
                             Off{"improved RRT* -shortcut", &PlanOptions::shortcut},
                             Off{"improved RRT* -prune", &PlanOptions::prune},
                             Off{"improved RRT* -tighten", &PlanOptions::tighten}}) {
        o = base;
        o.*off.flag = false;
        entries.push_back({off.label, true, planning::PlannerKind::kImprovedRrtStar, o, {}});
      }
      o = base;
      o.seed_trees = true;
      entries.push_back({"improved RRT* +seed", true, planning::PlannerKind::kImprovedRrtStar, o, {}});
      o = base;
      o.informed = o.shortcut = o.connect_first = o.prune = o.seed_trees = o.tighten = false;
      entries.push_back({"improved RRT* plain", true, planning::PlannerKind::kImprovedRrtStar, o, {}});
    }
    if (!a->no_ompl) {
      peers::seedOmpl(a->seed);
      for (const auto& l : peers::omplPlannerLabels()) entries.push_back({l, false, planning::PlannerKind::kRrt, base, {}});
    }
    if (!a->only.empty()) {
      for (const auto& l : a->only)
        if (std::none_of(entries.begin(), entries.end(), [&](const Entry& e) { return e.label == l; }))
          badOption("--planners", "unknown planner '" + l + "' (labels as in the table; ablations need --ablations)");
      entries.erase(std::remove_if(entries.begin(), entries.end(),
                                   [&](const Entry& e) {
                                     return std::find(a->only.begin(), a->only.end(), e.label) == a->only.end();
                                   }),
                    entries.end());
    }

    planning::StopCondition stop;
    stop.max_time_s = a->time_s;
    if (a->iterations > 0) stop.max_iterations = static_cast<std::uint64_t>(a->iterations);
    stop.cancel = []() { return g_stop_requested.load(); };

    // Every planner, ours and OMPL's, runs on the same warm heap whatever ran before it.
    naograsp::keepFreedMemory();
    // Runs interleave the planners, so machine load drifts affect all of them alike. On SIGINT/SIGTERM the
    // running planner stops at its next poll; the unfinished round is dropped, the complete ones are kept.
    Progress progress("bench planners", static_cast<std::size_t>(a->runs) * entries.size());
    std::size_t done = 0;
    int complete = 0;
    for (int run = 0; run < a->runs && !g_stop_requested; ++run) {
      for (auto& e : entries) {
        if (g_stop_requested) break;
        Rng rng(a->seed + run);
        planning::PlanResult r =
            e.ours ? planning::plan(e.planner, s.problem, *checker, scenarioPlannerSettings(s, e.options), rng, stop)
                   : peers::runOmplPlanner(e.label, s, *checker, stop);
        if (r.status == Status::kInvalidInput) throw CommandError(kExitBadInput, a->scenario + ": " + r.message);
        r.path.shrink_to_fit();
        e.runs.push_back(std::move(r));
        progress.update(++done, e.label);
      }
      if (!g_stop_requested) complete = run + 1;
    }
    progress.finish();
    const bool interrupted = g_stop_requested.load();
    if (interrupted) {
      if (complete == 0) throw CommandError(kExitInterrupted, "interrupted during the first round of runs; nothing written");
      for (auto& e : entries) e.runs.resize(static_cast<std::size_t>(complete));
    }

    // Target cost: 1.01 x the known optimum, else 1.02 x the best cost any planner found.
    double best_any = kInf;
    for (const auto& e : entries)
      for (const auto& r : e.runs)
        if (r.solved()) best_any = std::min(best_any, r.cost);
    const bool have_opt = std::isfinite(s.optimum_cost);
    const double target = have_opt ? 1.01 * s.optimum_cost : 1.02 * best_any;

    double t_max = 0.0;
    for (const auto& e : entries)
      for (const auto& r : e.runs) t_max = std::max(t_max, r.time_s);
    std::vector<double> checkpoints;
    for (double t : {0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0, 5.0, 10.0})
      if (t <= t_max * 1.0001) checkpoints.push_back(t);

    nlohmann::json jp = nlohmann::json::array();
    std::vector<CostCurve> curves;
    struct Summary {
      double success, points, cost, time, first, to_target, iters;
    };
    std::vector<Summary> sums;
    for (const auto& e : entries) {
      Summary sm{0, 0, 0, 0, 0, 0, 0};
      std::vector<double> firsts, targets, ts;
      int ok = 0;
      for (const auto& r : e.runs) {
        firsts.push_back(r.solved() ? r.first_solution_time_s : kInf);
        const double tt = r.timeToCost(target);
        targets.push_back(tt >= 0 ? tt : kInf);
        sm.time += r.time_s;
        sm.iters += static_cast<double>(r.iterations);
        if (!r.solved()) continue;
        ++ok;
        sm.points += static_cast<double>(r.path.size());
        sm.cost += r.cost;
      }
      const double n = static_cast<double>(e.runs.size());
      sm.success = ok / n;
      sm.points = ok ? sm.points / ok : kInf;
      sm.cost = ok ? sm.cost / ok : kInf;
      sm.time /= n;
      sm.iters /= n;
      sm.first = median(firsts);
      sm.to_target = median(targets);
      sums.push_back(sm);
      nlohmann::json cp = nlohmann::json::object();
      for (double t : checkpoints) {
        std::vector<double> c;
        for (const auto& r : e.runs) c.push_back(r.costAtTime(t));
        cp[fmt(t, "%g")] = num(median(c));
      }
      CostCurve curve;
      curve.label = e.label;
      const double lt0 = std::log10(1e-4), lt1 = std::log10(std::max(t_max, 2e-4));
      for (int k = 0; k <= 80; ++k) {
        const double t = std::pow(10.0, lt0 + (lt1 - lt0) * k / 80.0);
        std::vector<double> c;
        for (const auto& r : e.runs) c.push_back(r.costAtTime(t));
        curve.time_s.push_back(t);
        curve.cost.push_back(median(c));
      }
      curves.push_back(std::move(curve));
      jp.push_back({{"name", e.label}, {"library", e.ours ? "naograsp" : "ompl"}, {"runs", e.runs.size()},
                    {"success_rate", sm.success}, {"mean_path_points", num(sm.points)}, {"mean_cost", num(sm.cost)},
                    {"mean_time_s", sm.time}, {"mean_iterations", sm.iters},
                    {"median_first_solution_s", num(sm.first)}, {"median_time_to_target_s", num(sm.to_target)},
                    {"median_cost_at_s", cp}});
    }

    auto find = [&](const std::string& l) -> const Summary* {
      for (std::size_t i = 0; i < entries.size(); ++i)
        if (entries[i].label == l) return &sums[i];
      return nullptr;
    };
    nlohmann::json ratios = nlohmann::json::object();
    const Summary* imp = find("improved RRT*");
    const Summary* star = find("RRT*");
    const Summary* rrt = find("RRT");
    const Summary* rc = find("OMPL RRTConnect");
    const Summary* bit = find("OMPL BITstar");
    if (imp && rc) ratios["first_solution_improved_over_ompl_rrtconnect"] = num(imp->first / rc->first);
    if (imp && bit) {
      // null when either median run never reached the target (the table shows which).
      const bool both = std::isfinite(imp->to_target) && std::isfinite(bit->to_target);
      ratios["time_to_target_improved_over_ompl_bitstar"] = both ? num(imp->to_target / bit->to_target) : nullptr;
      ratios["median_reaches_target_improved_bitstar"] = {std::isfinite(imp->to_target), std::isfinite(bit->to_target)};
    }
    if (a->iterations > 0 && star) {
      if (const Summary* o = find("OMPL RRTstar(radius)")) {
        ratios["time_per_iteration_ompl_rrtstar_radius_over_ours_rrtstar"] =
            num((o->time / o->iters) / (star->time / star->iters));
      }
      if (const Summary* o = find("OMPL RRTstar"))
        ratios["time_per_iteration_ompl_rrtstar_knearest_over_ours_rrtstar"] =
            num((o->time / o->iters) / (star->time / star->iters));
    }
    if (imp && star && rrt)
      ratios["paper_ordering_cost_improved_le_rrtstar_lt_rrt"] = imp->cost <= star->cost && star->cost < rrt->cost;
    // Ablations: each variant's median time to first path and to the target over the full improved RRT*'s.
    if (imp)
      for (std::size_t i = 0; i < entries.size(); ++i)
        if (entries[i].label.rfind("improved RRT* ", 0) == 0) {
          const bool both = std::isfinite(sums[i].to_target) && std::isfinite(imp->to_target);
          ratios["ablation"][entries[i].label] = {
              {"first_solution_over_full", num(sums[i].first / imp->first)},
              {"time_to_target_over_full", both ? num(sums[i].to_target / imp->to_target) : nullptr}};
        }

    nlohmann::json j = {{"scenario", s.name}, {"file", a->scenario}, {"runs", complete}, {"seed", a->seed},
                        {"time_budget_s", a->time_s}, {"ompl", peers::haveOmpl() && !a->no_ompl},
                        {"target_cost", num(target)},
                        {"target_rule", have_opt ? "1.01 x reference.optimum_cost" : "1.02 x best cost found"},
                        {"best_cost_found", num(best_any)}, {"planners", jp}, {"ratios", ratios}};
    if (a->iterations > 0) j["iteration_budget"] = a->iterations;
    if (interrupted) j["interrupted_runs_requested"] = a->runs;
    if (have_opt) j["optimum_cost"] = s.optimum_cost;

    ensureDirectory(out);
    writeFileAtomic(out + "/bench.json", j.dump(2) + "\n");
    drawCostPng(out + "/cost_vs_time.png",
                s.name + ": median best cost over " + std::to_string(complete) + " runs",
                curves, have_opt ? s.optimum_cost : best_any);

    const auto finish = [&]() {
      if (interrupted)
        throw CommandError(kExitInterrupted, "interrupted after " + std::to_string(complete) + " of " +
                                                 std::to_string(a->runs) + " runs per planner; wrote " + out +
                                                 "/bench.json and cost_vs_time.png for the complete runs");
      return 0;
    };
    if (a->json) {
      printJson(j);
      return finish();
    }
    std::printf("%s, %d runs, budget %s; target cost %.3f (%s)\n", s.name.c_str(), complete,
                a->iterations > 0 ? (std::to_string(a->iterations) + " iterations").c_str()
                                  : (fmt(a->time_s, "%g") + " s").c_str(),
                target, have_opt ? "1.01 x optimum" : "1.02 x best found");
    std::printf("%-26s %7s %7s %9s %10s %11s %12s %10s\n", "planner", "success", "points", "cost", "time_s",
                "first_ms", "to_target_ms", "iters");
    for (std::size_t i = 0; i < entries.size(); ++i) {
      const Summary& m = sums[i];
      std::printf("%-26s %7.2f %7s %9s %10s %11s %12s %10.0f\n", entries[i].label.c_str(), m.success,
                  fmt(m.points, "%.1f").c_str(), fmt(m.cost).c_str(), fmt(m.time, "%.4f").c_str(),
                  fmt(m.first * 1e3, "%.3f").c_str(), fmt(m.to_target * 1e3, "%.2f").c_str(), m.iters);
    }
    std::printf("median cost at t (s):");
    for (double t : checkpoints) std::printf(" %8s", fmt(t, "%g").c_str());
    std::printf("\n");
    for (std::size_t i = 0; i < entries.size(); ++i) {
      std::printf("  %-26s", entries[i].label.c_str());
      for (double t : checkpoints) {
        const auto& v = jp[i]["median_cost_at_s"][fmt(t, "%g")];
        std::printf(" %8s", v.is_null() ? "-" : fmt(v.get<double>(), "%.2f").c_str());
      }
      std::printf("\n");
    }
    std::printf("ratios: %s\n", ratios.dump().c_str());
    std::printf("wrote %s/bench.json, %s/cost_vs_time.png\n", out.c_str(), out.c_str());
    return finish();
  });
}

}  // namespace naograsp::app
