#include "naograsp/peers/ompl_runner.hpp"

#include <atomic>
#include <algorithm>
#include <cmath>
#include <limits>

#include "naograsp/core/timer.hpp"

#if NAOGRASP_HAVE_OMPL
#include <ompl/base/MotionValidator.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/RealVectorStateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRT.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>
#endif

namespace naograsp::peers {

#if NAOGRASP_HAVE_OMPL
namespace ob = ompl::base;
namespace og = ompl::geometric;

namespace {

JointVector toVec(const ob::State* s, int dim) {
  const auto* r = s->as<ob::RealVectorStateSpace::StateType>();
  JointVector q(dim);
  for (int i = 0; i < dim; ++i) q[i] = r->values[i];
  return q;
}

struct Counters {
  std::atomic<std::uint64_t> states{0}, motions{0};
};

class Validity : public ob::StateValidityChecker {
 public:
  Validity(const ob::SpaceInformationPtr& si, const planning::StateChecker& c, int dim, Counters& n)
      : ob::StateValidityChecker(si), c_(c), dim_(dim), n_(n) {}
  bool isValid(const ob::State* s) const override {
    ++n_.states;
    return c_.isValid(toVec(s, dim_));
  }

 private:
  const planning::StateChecker& c_;
  int dim_;
  Counters& n_;
};

class Motion : public ob::MotionValidator {
 public:
  Motion(const ob::SpaceInformationPtr& si, const planning::StateChecker& c, int dim, Counters& n)
      : ob::MotionValidator(si), c_(c), dim_(dim), n_(n) {}
  bool checkMotion(const ob::State* a, const ob::State* b) const override {
    ++n_.motions;
    const bool ok = c_.isMotionValid(toVec(a, dim_), toVec(b, dim_));
    if (ok) ++valid_;
    else ++invalid_;
    return ok;
  }
  bool checkMotion(const ob::State* a, const ob::State* b, std::pair<ob::State*, double>& last) const override {
    ++n_.motions;
    const JointVector qa = toVec(a, dim_), qb = toVec(b, dim_);
    if (c_.isMotionValid(qa, qb)) {
      ++valid_;
      return true;
    }
    ++invalid_;
    // Valid prefixes shrink monotonically: bisect for the last valid fraction.
    double lo = 0.0, hi = 1.0;
    for (int i = 0; i < 30; ++i) {
      const double mid = 0.5 * (lo + hi);
      if (c_.isMotionValid(qa, qa + mid * (qb - qa))) lo = mid;
      else hi = mid;
    }
    if (last.first) si_->getStateSpace()->interpolate(a, b, lo, last.first);
    last.second = lo;
    return false;
  }

 private:
  const planning::StateChecker& c_;
  int dim_;
  Counters& n_;
};

}  // namespace

bool haveOmpl() { return true; }

std::vector<std::string> omplPlannerLabels() {
  return {"OMPL RRT", "OMPL RRTstar", "OMPL RRTstar(radius)", "OMPL RRTConnect", "OMPL InformedRRTstar",
          "OMPL BITstar"};
}

void seedOmpl(std::uint64_t seed) {
  static bool done = false;
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  if (!done) ompl::RNG::setSeed(static_cast<std::uint_fast32_t>(seed));
  done = true;
}

planning::PlanResult runOmplPlanner(const std::string& label, const planning::Scenario& s,
                                    const planning::StateChecker& checker, const planning::StopCondition& stop) {
  ompl::msg::setLogLevel(ompl::msg::LOG_NONE);
  const int dim = s.dim();
  auto space = std::make_shared<ob::RealVectorStateSpace>(dim);
  ob::RealVectorBounds bounds(dim);
  for (int i = 0; i < dim; ++i) {
    bounds.setLow(i, s.problem.low[i]);
    bounds.setHigh(i, s.problem.high[i]);
  }
  space->setBounds(bounds);
  auto si = std::make_shared<ob::SpaceInformation>(space);
  Counters counts;
  si->setStateValidityChecker(std::make_shared<Validity>(si, checker, dim, counts));
  si->setMotionValidator(std::make_shared<Motion>(si, checker, dim, counts));
  si->setup();
  auto pdef = std::make_shared<ob::ProblemDefinition>(si);
  ob::ScopedState<> start(space), goal(space);
  for (int i = 0; i < dim; ++i) {
    start[i] = s.problem.start[i];
    goal[i] = s.problem.goal[i];
  }
  pdef->setStartAndGoalStates(start, goal, s.problem.goal_radius);
  auto obj = std::make_shared<ob::PathLengthOptimizationObjective>(si);
  obj->setCostThreshold(ob::Cost(0.0));  // never "good enough": anytime planners use the whole budget
  pdef->setOptimizationObjective(obj);

  ob::PlannerPtr planner;
  if (label == "OMPL RRT") {
    auto p = std::make_shared<og::RRT>(si);
    p->setRange(s.step);
    planner = p;
  } else if (label == "OMPL RRTstar" || label == "OMPL RRTstar(radius)") {
    auto p = std::make_shared<og::RRTstar>(si);
    p->setRange(s.step);
    p->setKNearest(label == "OMPL RRTstar");
    planner = p;
  } else if (label == "OMPL RRTConnect") {
    auto p = std::make_shared<og::RRTConnect>(si);
    p->setRange(s.step);
    planner = p;
  } else if (label == "OMPL InformedRRTstar") {
    auto p = std::make_shared<og::InformedRRTstar>(si);
    p->setRange(s.step);
    planner = p;
  } else if (label == "OMPL BITstar") {
    planner = std::make_shared<og::BITstar>(si);
  } else {
    planning::PlanResult r;
    r.status = Status::kInvalidInput;
    r.message = "unknown OMPL planner " + label;
    return r;
  }
  planner->setProblemDefinition(pdef);
  planner->setup();

  planning::PlanResult r;
  Stopwatch watch;
  auto pathOf = [&](std::vector<JointVector> p) {
    if (p.size() >= 2 && (p.front() - s.problem.start).norm() > (p.back() - s.problem.start).norm())
      std::reverse(p.begin(), p.end());
    return planning::truncateAtGoal(p, s.problem.goal, s.problem.goal_radius);
  };
  auto offer = [&](std::vector<JointVector> p) {
    p = pathOf(std::move(p));
    if (p.empty() || (p.back() - s.problem.goal).norm() > s.problem.goal_radius + 1e-9) return;
    const double c = planning::pathLength(p);
    if (!(c < r.cost)) return;
    const double t = watch.elapsedS();
    if (r.cost_history.empty()) {
      r.first_solution_time_s = t;
      r.first_solution_cost = c;
    }
    r.path = std::move(p);
    r.cost = c;
    r.cost_history.push_back({t, 0, c});
  };
  pdef->setIntermediateSolutionCallback(
      [&](const ob::Planner*, const std::vector<const ob::State*>& states, const ob::Cost cost) {
        std::vector<JointVector> p;
        for (const ob::State* st : states) p.push_back(toVec(st, dim));
        if (p.size() >= 2 && (p.front() - s.problem.start).norm() > (p.back() - s.problem.start).norm())
          std::reverse(p.begin(), p.end());
        if (p.empty() || (p.front() - s.problem.start).norm() > 1e-9) p.insert(p.begin(), s.problem.start);
        if ((p.back() - s.problem.goal).norm() <= s.problem.goal_radius + 1e-9) {
          offer(std::move(p));
          return;
        }
        // RRTstar and InformedRRTstar report the path without its goal state (OMPL 1.5, "to simplify
        // code"), with the cost to that state. The last edge enters the ball at least
        // |p_last - goal| - R after p_last and at most cost - length(p) after it; take the lower bound
        // (never worse for OMPL than its true truncated cost).
        const double head = planning::pathLength(p);
        const double rest = std::max(0.0, (p.back() - s.problem.goal).norm() - s.problem.goal_radius);
        const double c = head + std::min(rest, std::max(0.0, cost.value() - head));
        if (!(c < r.cost)) return;
        const double t = watch.elapsedS();
        if (r.cost_history.empty()) {
          r.first_solution_time_s = t;
          r.first_solution_cost = c;
        }
        r.cost = c;
        r.cost_history.push_back({t, 0, c});
      });
  std::uint64_t polls = 0;
  const std::uint64_t max_polls = stop.max_iterations;
  const double max_t = stop.max_time_s;
  ob::PlannerTerminationCondition ptc([&]() {
    ++polls;
    return polls > max_polls || ((polls & 15u) == 0 && watch.elapsedS() >= max_t) ||
           (stop.cancel && (polls & 255u) == 0 && stop.cancel());
  });
  watch.restart();
  const ob::PlannerStatus st = planner->solve(ptc);
  r.time_s = watch.elapsedS();
  if (st == ob::PlannerStatus::EXACT_SOLUTION) {
    auto* gp = pdef->getSolutionPath()->as<og::PathGeometric>();
    std::vector<JointVector> p;
    for (std::size_t i = 0; i < gp->getStateCount(); ++i) p.push_back(toVec(gp->getState(i), dim));
    p = pathOf(std::move(p));
    if (!p.empty() && (p.back() - s.problem.goal).norm() <= s.problem.goal_radius + 1e-9) {
      const double c = planning::pathLength(p);
      // Planners without intermediate callbacks (RRT, RRTConnect) report their one path at the end.
      if (r.cost_history.empty()) {
        r.first_solution_time_s = r.time_s;
        r.first_solution_cost = c;
        r.cost_history.push_back({r.time_s, 0, c});
      }
      r.path = std::move(p);
      r.cost = c;  // the final path measured exactly (history entries may be lower bounds, see above)
    }
  }
  r.iterations = polls;
  if (auto* p = dynamic_cast<og::RRTstar*>(planner.get())) r.iterations = p->numIterations();
  if (auto* p = dynamic_cast<og::BITstar*>(planner.get())) r.iterations = p->numIterations();
  ob::PlannerData data(si);
  planner->getPlannerData(data);
  r.nodes = data.numVertices();
  r.state_checks = counts.states;
  r.motion_checks = counts.motions;
  r.status = r.path.empty() ? Status::kTimeout : Status::kOk;
  if (r.path.empty()) r.message = "no exact solution within the budget";
  return r;
}

#else

bool haveOmpl() { return false; }
std::vector<std::string> omplPlannerLabels() { return {}; }
void seedOmpl(std::uint64_t) {}
planning::PlanResult runOmplPlanner(const std::string& label, const planning::Scenario&, const planning::StateChecker&,
                                    const planning::StopCondition&) {
  planning::PlanResult r;
  r.status = Status::kFailed;
  r.message = "built without OMPL (" + label + ")";
  return r;
}

#endif

}  // namespace naograsp::peers
