// The composition layer (issue #16): the planner seam adds nothing to the planners it calls, the scenario
// checker is the grasp run's arm model inside the scenario's bounds, the workflows honour cancel and
// progress callbacks, the grasp run's named stages give what the whole run reports, and configuration
// errors name the file the value came from with the value printed as %g.
#include <gtest/gtest.h>

#include <filesystem>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/planning/plan.hpp"
#include "naograsp/planning/scenario.hpp"
#include "naograsp/workflow/grasp_run.hpp"
#include "naograsp/workflow/map_from_captures.hpp"
#include "naograsp/workflow/scenario_checker.hpp"
#include "paper_scenes.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

namespace fs = std::filesystem;

std::string repo(const std::string& rel) { return test::sourceDir() + "/" + rel; }

TEST(PlannerSeam, ParsesTheThreeNamesAndRefusesOthersNamingTheKey) {
  using planning::PlannerKind;
  for (const auto k : {PlannerKind::kRrt, PlannerKind::kRrtStar, PlannerKind::kImprovedRrtStar})
    EXPECT_EQ(planning::parsePlannerKind(planning::toString(k), "x"), k);
  try {
    planning::parsePlannerKind("bitstar", "grasp.yaml: planner.name");
    ADD_FAILURE() << "bitstar accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("grasp.yaml: planner.name = 'bitstar'"), std::string::npos) << e.what();
  }
}

TEST(PlannerSeam, PlanGivesExactlyWhatThePlannerItCallsGives) {
  const auto s = planning::loadScenario(repo("tests/data/scenarios/plane2d_two_quads.yaml"));
  const auto checker = workflow::makeScenarioChecker(s);
  planning::PlannerSettings st;
  st.step = s.step;
  const auto stop = planning::StopCondition::iterations(static_cast<std::uint64_t>(s.iterations));
  for (std::uint64_t seed = 1; seed <= 3; ++seed) {
    Rng a(seed), b(seed), c(seed), d(seed), e(seed), f(seed);
    planning::RrtSettings rs;
    rs.step = s.step;
    const auto r1 = planning::plan(planning::PlannerKind::kRrt, s.problem, *checker, st, a, stop);
    const auto r2 = planning::planRrt(s.problem, *checker, rs, b, stop);
    EXPECT_EQ(r1.path, r2.path);
    const auto s1 = planning::plan(planning::PlannerKind::kRrtStar, s.problem, *checker, st, c, stop);
    const auto s2 = planning::planRrtStar(s.problem, *checker, st, d, stop);
    EXPECT_EQ(s1.path, s2.path);
    EXPECT_EQ(s1.cost, s2.cost);
    const auto i1 = planning::plan(planning::PlannerKind::kImprovedRrtStar, s.problem, *checker, st, e, stop);
    const auto i2 = planning::planImprovedRrtStar(s.problem, *checker, st, f, stop);
    EXPECT_EQ(i1.path, i2.path);
    EXPECT_TRUE(i1.solved());
  }
}

TEST(ScenarioChecker, ArmScenariosUseTheGraspRunsArmModelInsideTheBounds) {
  const auto s = planning::loadScenario(repo("tests/data/scenarios/nao_right_arm_box.yaml"));
  const auto checker = workflow::makeScenarioChecker(s);
  const auto cfg = workflow::scenarioArmConfig(s);
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const mapping::ArmStateChecker reference(arm, cfg, nullptr, mapping::CheckMode::kExact);
  EXPECT_EQ(cfg.static_boxes.size(), 1u);
  EXPECT_FALSE(cfg.has_head);
  Rng rng(9);
  int collisions = 0;
  for (int i = 0; i < 3000; ++i) {
    JointVector q(4);
    for (int j = 0; j < 4; ++j) q[j] = rng.uniform(s.problem.low[j], s.problem.high[j]);
    const bool valid = reference.isValid(q);
    EXPECT_EQ(checker->isValid(q), valid) << q.transpose();
    collisions += !valid;
  }
  EXPECT_GT(collisions, 100);
  // Inside the joint limits but outside the scenario's bounds: invalid for the scenario.
  auto narrow = s;
  narrow.problem.high[0] = s.problem.start[0] - 0.01;
  narrow.problem.goal[0] = std::min(narrow.problem.goal[0], narrow.problem.high[0]);
  const auto bounded = workflow::makeScenarioChecker(narrow);
  EXPECT_TRUE(reference.isValid(s.problem.start));
  EXPECT_FALSE(bounded->isValid(s.problem.start));
  EXPECT_FALSE(bounded->isMotionValid(s.problem.goal, s.problem.start));
  // A robot scenario with a check resolution the arm model cannot honour is refused naming the key.
  auto bad = s;
  bad.check_resolution = 1e-5;
  try {
    workflow::makeScenarioChecker(bad);
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("check_resolution = 1e-05"), std::string::npos) << e.what();
  }
}

TEST(ScenarioChecker, ArmMotionBetweenValidStatesAgreesWithTheFullMotionCheck) {
  // The planners skip re-checking ends they know valid; between valid states that must change nothing,
  // and the scenario's bounds still apply. Reference: the exact arm model sampled at the same step.
  const auto s = planning::loadScenario(repo("tests/data/scenarios/nao_right_arm_box.yaml"));
  const auto checker = workflow::makeScenarioChecker(s);
  const auto arm = kinematics::ArmModel::nao(kinematics::Side::kRight, 4);
  const mapping::ArmStateChecker reference(arm, workflow::scenarioArmConfig(s), nullptr, mapping::CheckMode::kExact);
  Rng rng(17);
  int pairs = 0, valid_motions = 0;
  while (pairs < 400) {
    JointVector a(4), b(4);
    for (int j = 0; j < 4; ++j) {
      a[j] = rng.uniform(s.problem.low[j], s.problem.high[j]);
      b[j] = rng.uniform(s.problem.low[j], s.problem.high[j]);
    }
    if (!checker->isValid(a) || !checker->isValid(b)) continue;
    ++pairs;
    const bool full = checker->isMotionValid(a, b);
    ASSERT_EQ(checker->isMotionValidBetweenValid(a, b), full) << a.transpose() << " -> " << b.transpose();
    ASSERT_EQ(reference.isMotionValid(a, b), full) << a.transpose() << " -> " << b.transpose();
    valid_motions += full;
  }
  EXPECT_GT(valid_motions, 40);  // both answers occur
  EXPECT_LT(valid_motions, 360);
  auto narrow = s;
  narrow.problem.high[0] = s.problem.start[0] - 0.01;
  const auto bounded = workflow::makeScenarioChecker(narrow);
  EXPECT_FALSE(bounded->isMotionValidBetweenValid(s.problem.goal, s.problem.start));
}

TEST(Workflows, MapFromCapturesHonoursCancelAndReportsProgress) {
  workflow::MapFromCapturesInput in;
  in.captures = {repo("clouds/grasp_clear.pcd"), repo("clouds/grasp_obstacle.pcd")};
  in.T_torso_camera = calibration::loadCalibration(repo("calib/calib.yaml"));
  const auto stopped = workflow::buildMapFromCaptures(in, [] { return true; });
  ASSERT_FALSE(stopped.ok());
  EXPECT_EQ(stopped.status(), Status::kCancelled);
  // Cancelled during insertion (after the loads): still nothing returned.
  int polls = 0;
  const auto late = workflow::buildMapFromCaptures(in, [&] { return ++polls > 3; });
  EXPECT_EQ(late.status(), Status::kCancelled);
  std::vector<std::size_t> steps;
  const auto built = workflow::buildMapFromCaptures(in, {}, [&](std::size_t done, std::size_t total, const std::string&) {
    EXPECT_EQ(total, 4u);
    steps.push_back(done);
  });
  ASSERT_TRUE(built.ok()) << built.message();
  EXPECT_EQ(steps, (std::vector<std::size_t>{0, 1, 2, 3}));
  ASSERT_EQ(built->captures.size(), 2u);
  EXPECT_GT(built->map->summary().occupied_voxels, 100u);
  // The obstacle capture holds the block the clear one lacks: more occupied voxels than the clear one alone.
  in.captures.pop_back();
  const auto clear = workflow::buildMapFromCaptures(in);
  ASSERT_TRUE(clear.ok());
  EXPECT_GT(built->map->summary().occupied_voxels, clear->map->summary().occupied_voxels);
}

TEST(Workflows, TheGraspRunsStagesGiveWhatTheWholeRunReports) {
  auto c = grasp::loadGraspConfig(repo("grasp/grasp.yaml"));
  c.grasp.mode = grasp::GraspMode::kCentre;  // checkWaypoints is the centre grasp's stage
  c.place_on_table = false;
  c.planner.time_s = 600;
  const auto& cloud = test::paperGraspScene("grasp_obstacle");
  const auto T = calibration::loadCalibration(repo("calib/calib.yaml"));
  const auto run = workflow::runGrasp(cloud, T, c);
  ASSERT_TRUE(run.ok()) << run.message();
  const auto target = workflow::perceiveTarget(cloud, T, c.perception);
  ASSERT_TRUE(target.ok());
  EXPECT_EQ(target->center_torso, run->target_center_torso);
  const auto map = workflow::buildObstacleMap(cloud, T, *target, c);
  ASSERT_TRUE(map.ok());
  EXPECT_EQ(map->points, run->map_points);
  EXPECT_EQ(map->map->summary().occupied_voxels, run->map->summary().occupied_voxels);
  const auto w = workflow::checkWaypoints(target->center_torso, c);
  ASSERT_TRUE(w.ok());
  ASSERT_EQ(w->size(), run->waypoints.size());
  for (std::size_t i = 0; i < w->size(); ++i) EXPECT_EQ((*w)[i].position, run->waypoints[i].position);
  // Cancelled before planning: the stage sequence stops with its status.
  const auto cancelled = workflow::runGrasp(cloud, T, c, {}, [] { return true; });
  EXPECT_EQ(cancelled.status(), Status::kCancelled);
}

TEST(Validation, ErrorsNameTheFileTheValueCameFromAndPrintSmallValuesAsG) {
  const std::string dir = test::makeTempDir("validation");
  writeFileAtomic(dir + "/perception.yaml", "cluster: {tolerance_m: 0.0000001}\n");
  writeFileAtomic(dir + "/grasp.yaml", "perception_config: perception.yaml\n");
  try {
    grasp::loadGraspConfig(dir + "/grasp.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find(dir + "/perception.yaml"), std::string::npos) << m;
    EXPECT_EQ(m.find("grasp.yaml"), std::string::npos) << "blamed the grasp file: " << m;
    EXPECT_NE(m.find("1e-07"), std::string::npos) << m;
  }
  writeFileAtomic(dir + "/map.yaml", "resolution_m: 0.0001\n");
  writeFileAtomic(dir + "/grasp2.yaml", "map_config: map.yaml\n");
  try {
    grasp::loadGraspConfig(dir + "/grasp2.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find(dir + "/map.yaml"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("0.0001"), std::string::npos) << e.what();
  }
  planning::PlannerSettings st;
  st.step = -1e-9;
  try {
    st.validate("scenario.yaml");
    ADD_FAILURE() << "accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("scenario.yaml: step = -1e-09"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace naograsp
