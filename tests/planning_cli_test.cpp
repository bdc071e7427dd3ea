// Tests of `naograsp plan` and `naograsp bench planners`: outputs written, bad scenario files rejected with
// file, key and reason and exit status 2, impossible problems exit 3, and the arm scenario's path checked
// against the arm checker (compiled in here from apps/, since tests link the modules only).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "naograsp/kinematics/forward.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/workflow/scenario_checker.hpp"
#include "naograsp/core/csv.hpp"
#include "naograsp/planning/scenario.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {
namespace fs = std::filesystem;

std::string scen(const std::string& f) { return test::sourceDir() + "/tests/data/scenarios/" + f; }

std::string writeTemp(const std::string& dir, const std::string& name, const std::string& text) {
  const std::string p = dir + "/" + name;
  std::ofstream(p) << text;
  return p;
}

TEST(PlanCli, WritesPathResultConfigAndDrawing) {
  const std::string out = test::makeTempDir("plan");
  const auto r = test::runApp("plan --scenario '" + scen("plane2d_two_quads.yaml") +
                              "' --planner irrtstar --seed 3 --iterations 3000 --out '" + out + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["status"], "ok");
  EXPECT_EQ(j["seed"], 3);
  EXPECT_GE(j["cost"].get<double>(), 53.266 - 1e-3);
  for (const char* f : {"path.csv", "result.json", "config.json", "plan.png"}) EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  EXPECT_GT(fs::file_size(out + "/plan.png"), 5000u);
  const CsvTable t = readNumericCsv(out + "/path.csv", {"q0", "q1"});
  ASSERT_EQ(t.rows.size(), j["path_points"].get<std::size_t>());
  EXPECT_DOUBLE_EQ(t.rows.front()[0], 2.0);
  EXPECT_DOUBLE_EQ(t.rows.front()[1], 2.0);
  // Same seed, same result file.
  const std::string out2 = test::makeTempDir("plan");
  const auto r2 = test::runApp("plan --scenario '" + scen("plane2d_two_quads.yaml") +
                               "' --planner irrtstar --seed 3 --iterations 3000 --out '" + out2 + "' --json");
  ASSERT_EQ(r2.exit_code, 0);
  EXPECT_EQ(nlohmann::json::parse(r2.out)["path"], j["path"]);
  fs::remove_all(out);
  fs::remove_all(out2);
}

TEST(PlanCli, BadScenariosExitTwoNamingFileKeyAndReason) {
  const std::string dir = test::makeTempDir("planbad");
  const std::string head = "name: t\ndim: 2\nbounds: [[0, 10], [0, 10]]\ngoal: [9, 9]\ngoal_radius: 0.5\nstep: 0.5\n";
  struct Bad {
    std::string text, expect;
  } cases[] = {
      {head + "start: [1, 1, 1]\n", "start has 3 values (expected 2"},
      {head + "start: [11, 1]\n", "start = [11, 1] is outside the bounds on axis 0"},
      {head + "start: [1, 1]\nobstacles:\n  - polygon: [[1,1],[5,1],[2,2],[1,5]]\n", "obstacles[0].polygon is not strictly convex"},
      {head + "start: [1, 1]\nspeed: 3\n", "speed"},
  };
  int k = 0;
  for (const auto& c : cases) {
    const std::string p = writeTemp(dir, "bad" + std::to_string(k++) + ".yaml", c.text);
    for (const std::string& cmd : {"plan --out '" + dir + "/o'", std::string("bench planners --runs 1 --no-ompl")}) {
      const auto r = test::runApp(cmd + " --scenario '" + p + "'");
      EXPECT_EQ(r.exit_code, 2) << cmd << ": " << r.err;
      EXPECT_NE(r.err.find(p + ": "), std::string::npos) << r.err;
      EXPECT_NE(r.err.find(c.expect), std::string::npos) << r.err;
      EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << "one line: " << r.err;
    }
  }
  EXPECT_FALSE(fs::exists(dir + "/o/result.json"));
  auto r = test::runApp("plan --scenario '" + scen("plane2d_two_quads.yaml") + "' --planner prm --out '" + dir + "/o'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--planner"), std::string::npos) << r.err;
  r = test::runApp("plan --scenario '" + dir + "/missing.yaml' --out '" + dir + "/o'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("missing.yaml"), std::string::npos);
  // Start in collision: reported before planning, exit 2.
  const std::string inside = writeTemp(dir, "inside.yaml", head + "start: [5, 5]\nobstacles:\n  - box: {min: [4, 4], max: [6, 6]}\n");
  r = test::runApp("plan --scenario '" + inside + "' --out '" + dir + "/o'");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("start is in collision (checked before planning)"), std::string::npos) << r.err;
  fs::remove_all(dir);
}

TEST(PlanCli, EnclosedGoalExitsThreeWithAClearMessage) {
  const std::string dir = test::makeTempDir("planenc");
  const std::string p = writeTemp(dir, "enc.yaml",
                                  "name: enclosed\ndim: 2\nbounds: [[0, 10], [0, 10]]\nstart: [1, 1]\ngoal: [9, 9]\n"
                                  "goal_radius: 0.5\nstep: 0.5\nobstacles:\n  - box: {min: [7, 7], max: [10, 7.5]}\n"
                                  "  - box: {min: [7, 7], max: [7.5, 10]}\n");
  const auto r = test::runApp("plan --scenario '" + p + "' --planner irrtstar --iterations 2000 --out '" + dir + "/o'");
  EXPECT_EQ(r.exit_code, 3) << r.err;
  EXPECT_NE(r.out.find("no path found within the budget (2000 iterations"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(dir + "/o/result.json"));
  EXPECT_FALSE(fs::exists(dir + "/o/path.csv"));
  fs::remove_all(dir);
}

TEST(BenchPlannersCli, SmallRunWritesTableJsonAndPlot) {
  const std::string out = test::makeTempDir("bench");
  const auto r = test::runApp("bench planners --scenario '" + scen("box3d_four_spheres.yaml") +
                              "' --runs 2 --time-s 0.03 --json --out '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["runs"], 2);
  std::set<std::string> names;
  for (const auto& p : j["planners"]) {
    names.insert(p["name"].get<std::string>());
    EXPECT_EQ(p["runs"], 2);
    EXPECT_GE(p["success_rate"].get<double>(), 0.0);
  }
  for (const char* n : {"RRT", "RRT*", "improved RRT*"}) EXPECT_TRUE(names.count(n)) << n;
  if (NAOGRASP_HAVE_OMPL) {
    for (const char* n : {"OMPL RRT", "OMPL RRTstar", "OMPL RRTstar(radius)", "OMPL RRTConnect",
                          "OMPL InformedRRTstar", "OMPL BITstar"})
      EXPECT_TRUE(names.count(n)) << n;
  }
  EXPECT_TRUE(fs::exists(out + "/bench.json"));
  EXPECT_GT(fs::file_size(out + "/cost_vs_time.png"), 5000u);
  // Every solved planner's mean cost respects the straight-line lower bound of the scenario file.
  for (const auto& p : j["planners"])
    if (!p["mean_cost"].is_null()) { EXPECT_GE(p["mean_cost"].get<double>(), 137.564 - 1e-3) << p["name"]; }
  fs::remove_all(out);
}

// An independent re-check of arm scenario states: the scenario's bounds, then FCL alone (the planner's
// checker runs the fast sphere cover first).
struct ExactArm {
  explicit ExactArm(const planning::Scenario& s)
      : scenario(s),
        model(kinematics::ArmModel::nao(kinematics::Side::kRight, s.dim())),
        exact(model, workflow::scenarioArmConfig(s), nullptr) {}
  bool isValid(const JointVector& q) const {
    for (int i = 0; i < q.size(); ++i)
      if (q[i] < scenario.problem.low[i] || q[i] > scenario.problem.high[i]) return false;
    return exact.isFree(q);
  }
  const planning::Scenario& scenario;
  kinematics::ArmModel model;
  mapping::FclArmChecker exact;
};

// The `path` of a `naograsp plan --json` result on the arm scenario: it starts at the start, ends in the goal
// region, and every edge re-validates with an exact checker at a 4x finer joint step than the planner's.
void expectArmPathRevalidates(const nlohmann::json& j, const planning::Scenario& s, const ExactArm& arm,
                              std::vector<JointVector>& path) {
  path.clear();
  for (const auto& q : j["path"]) {
    JointVector v(4);
    for (int i = 0; i < 4; ++i) v[i] = q[i].get<double>();
    path.push_back(v);
  }
  ASSERT_GE(path.size(), 3u);
  EXPECT_LT((path.front() - s.problem.start).norm(), 1e-9);
  EXPECT_LE((path.back() - s.problem.goal).norm(), s.problem.goal_radius + 1e-9);
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    const int n = 4 * static_cast<int>(std::ceil((path[i + 1] - path[i]).cwiseAbs().maxCoeff() / s.check_resolution));
    for (int k = 0; k <= n; ++k)
      ASSERT_TRUE(arm.isValid(path[i] + (path[i + 1] - path[i]) * (double(k) / std::max(n, 1))))
          << "edge " << i << " step " << k;
  }
}

TEST(ArmScenario, StraightJointPathCollidesAndPlannedPathRevalidates) {
  const planning::Scenario s = planning::loadScenario(scen("nao_right_arm_box.yaml"));
  const ExactArm arm(s);
  const auto checker = workflow::makeScenarioChecker(s);
  ASSERT_TRUE(arm.isValid(s.problem.start));
  ASSERT_TRUE(arm.isValid(s.problem.goal));
  EXPECT_FALSE(checker->isMotionValid(s.problem.start, s.problem.goal)) << "the box must block the straight joint path";
  bool blocked = false;  // ... and the exact checker agrees: some state on it collides
  for (int k = 0; k <= 400; ++k)
    blocked |= !arm.isValid(s.problem.start + (s.problem.goal - s.problem.start) * (k / 400.0));
  EXPECT_TRUE(blocked);
  // The hand point of the model's FK agrees with the documented zero pose (218.70, -113.00, 87.69) mm.
  EXPECT_NEAR((kinematics::handPosition(arm.model, JointVector::Zero(4)) - Vec3(0.21870, -0.11300, 0.08769)).norm(),
              0.0, 1e-4);

  const std::string out = test::makeTempDir("planarm");
  const auto r = test::runApp("plan --scenario '" + scen("nao_right_arm_box.yaml") +
                              "' --planner irrtstar --seed 2 --iterations 1500 --out '" + out + "' --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::vector<JointVector> path;
  expectArmPathRevalidates(nlohmann::json::parse(r.out), s, arm, path);
  const CsvTable t = readNumericCsv(out + "/path.csv", {"q0", "q1", "q2", "q3", "hand_x_m", "hand_y_m", "hand_z_m"});
  EXPECT_EQ(t.rows.size(), path.size());
  fs::remove_all(out);
}

TEST(BenchPlannersCli, AblationsRunEveryVariantAndTheFilterKeepsOnlyNamedPlanners) {
  const std::string out = test::makeTempDir("benchabl");
  const auto r = test::runApp("bench planners --scenario '" + scen("plane2d_two_quads.yaml") +
                              "' --runs 2 --time-s 0.02 --ablations --no-ompl --json --out '" + out + "'");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  std::set<std::string> names;
  for (const auto& p : j["planners"]) {
    names.insert(p["name"].get<std::string>());
    EXPECT_EQ(p["success_rate"].get<double>(), 1.0) << p["name"];
    EXPECT_GE(p["mean_cost"].get<double>(), 53.266 - 1e-3) << p["name"];  // reference.optimum_cost
  }
  for (const char* n : {"RRT* (no grid)", "improved RRT* -grid", "improved RRT* -connect", "improved RRT* -bridge", "improved RRT* -informed",
                        "improved RRT* -lazy", "improved RRT* -shortcut", "improved RRT* -prune",
                        "improved RRT* -tighten", "improved RRT* +seed", "improved RRT* plain"}) {
    EXPECT_TRUE(names.count(n)) << n;
    if (std::string(n).rfind("improved", 0) == 0) { EXPECT_TRUE(j["ratios"]["ablation"].contains(n)) << n; }
  }
  fs::remove_all(out);

  const auto f = test::runApp("bench planners --scenario '" + scen("plane2d_two_quads.yaml") +
                              "' --runs 1 --time-s 0.01 --no-ompl --planners 'RRT,improved RRT*' --json --out '" +
                              out + "'");
  ASSERT_EQ(f.exit_code, 0) << f.err;
  const auto jf = nlohmann::json::parse(f.out);
  ASSERT_EQ(jf["planners"].size(), 2u);
  EXPECT_EQ(jf["planners"][0]["name"], "RRT");
  EXPECT_EQ(jf["planners"][1]["name"], "improved RRT*");
  fs::remove_all(out);

  const auto bad = test::runApp("bench planners --scenario '" + scen("plane2d_two_quads.yaml") +
                                "' --runs 1 --no-ompl --planners 'improved RRT* -tighten' --out '" + out + "'");
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--planners"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("improved RRT* -tighten"), std::string::npos) << bad.err;
  EXPECT_EQ(std::count(bad.err.begin(), bad.err.end(), '\n'), 1) << bad.err;
  EXPECT_FALSE(fs::exists(out + "/bench.json"));
  fs::remove_all(out);
}

TEST(ArmScenario, EveryImprovedRrtStarOptionGivesPathsThatRevalidateFiner) {
  const planning::Scenario s = planning::loadScenario(scen("nao_right_arm_box.yaml"));
  const ExactArm arm(s);
  for (const char* flags : {"--no-connect", "--no-bridge", "--no-prune", "--seed-trees", "--no-informed --no-shortcut"}) {
    SCOPED_TRACE(flags);
    const std::string out = test::makeTempDir("planarmopt");
    const auto r = test::runApp("plan --scenario '" + scen("nao_right_arm_box.yaml") +
                                "' --planner irrtstar --seed 4 --iterations 1200 " + flags + " --out '" + out +
                                "' --json");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    std::vector<JointVector> path;
    expectArmPathRevalidates(nlohmann::json::parse(r.out), s, arm, path);
    fs::remove_all(out);
  }
}

TEST(ArmScenario, LoaderRejectsArmScenarioMistakes) {
  const std::string base =
      "name: a\nrobot: nao_right_arm\nbounds: [[-2, 2], [-1.3, 0.3], [-2, 2], [0.04, 1.5]]\nstart: [1, -0.2, 0, 0.2]\n"
      "goal: [-0.7, -0.2, 0, 0.2]\ngoal_radius: 0.05\nstep: 0.1\ntorso: {min: [-0.06, -0.07, -0.12], max: [0.06, 0.07, 0.13]}\n";
  auto err = [](const std::string& t) {
    try {
      planning::parseScenario(t, "arm.yaml");
    } catch (const ConfigError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(err(base + "dim: 4\n"), "no error");
  EXPECT_NE(err(base + "dim: 3\n").find("arm.yaml: dim = 3 (nao_right_arm plans 4 or 5 joints)"), std::string::npos);
  EXPECT_NE(err(base + "dim: 4\nobstacles:\n  - box: {min: [0, 0], max: [1, 1]}\n").find("obstacles[0].box.min has 2 values (expected 3"),
            std::string::npos);
  EXPECT_NE(err(base + "dim: 4\nrobot_colour: red\n").find("robot_colour"), std::string::npos);
  EXPECT_NE(err(std::string(base).replace(base.find("nao_right_arm"), 13, "nao_left_leg") + "dim: 4\n").find("known robots"),
            std::string::npos);
}

}  // namespace
}  // namespace naograsp

namespace naograsp {
namespace {

TEST(PlanCli, NegativeBudgetsAndSeedsAreRefusedNamingTheOption) {
  const std::string s = "'" + test::sourceDir() + "/tests/data/scenarios/plane2d_two_quads.yaml'";
  const std::string out = test::makeTempDir("negopts");
  const std::pair<std::string, std::string> cases[] = {
      {"plan --scenario " + s + " --time-s -1", "--time-s"},
      {"plan --scenario " + s + " --iterations -1", "--iterations"},
      {"plan --scenario " + s + " --seed -1", "--seed"},
      {"bench planners --scenario " + s + " --seed -1 --no-ompl", "--seed"},
      {"bench planners --scenario " + s + " --time-s -0.5 --no-ompl", "--time-s"},
      // The scene is simulate's positional argument (there is no --scene: now named as an unknown option).
      {"simulate '" + test::sourceDir() + "/clouds/grasp_clear.yaml' --seed -1", "--seed"},
  };
  for (const auto& [args, option] : cases) {
    const auto r = test::runApp(args + " --out '" + out + "/o'");
    EXPECT_EQ(r.exit_code, 2) << args << "\n" << r.err;
    EXPECT_NE(r.err.find(option), std::string::npos) << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_LT(r.err.size(), 200u) << "a short message: " << r.err;
    EXPECT_FALSE(fs::exists(out + "/o")) << args;
  }
}

}  // namespace
}  // namespace naograsp
