// Inputs the fuzzers once crashed on (tests/fuzz/regressions/<target>_*.{yaml,csv,pcd,txt}): each must now be
// accepted or rejected with the project's own ConfigError / IoError, never anything else. The prefix names
// the fuzz target; the input goes through the same entry points that target calls.
#include <gtest/gtest.h>

#include <filesystem>

#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/calibration/joint_log.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/csv.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/mapping/arm_collision.hpp"
#include "naograsp/mapping/occupancy_map.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/perception/pipeline.hpp"
#include "naograsp/perception/simulate.hpp"
#include "naograsp/planning/scenario.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

namespace fs = std::filesystem;

/// Runs one loader; an escaping exception other than ConfigError / IoError is a failure naming the input.
template <class F>
void expectOrdinary(const std::string& name, const char* loader, F&& f) {
  try {
    f();
  } catch (const ConfigError&) {
  } catch (const IoError&) {
  } catch (const std::exception& ex) {
    ADD_FAILURE() << name << " (" << loader << "): escaped as " << typeid(ex).name() << ": " << ex.what();
  }
}

TEST(FuzzRegressions, EveryRecordedCrashIsNowAnOrdinaryOutcome) {
  const fs::path dir = fs::path(test::sourceDir()) / "tests/fuzz/regressions";
  int cases = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    const std::string path = e.path().string();
    const std::string text = readFile(path);
    ++cases;
    const auto starts = [&](const char* p) { return name.rfind(p, 0) == 0; };
    if (starts("scenario_")) {
      expectOrdinary(name, "parseScenario", [&] { planning::parseScenario(text, path); });
    } else if (starts("calibration_")) {
      expectOrdinary(name, "loadCalibration", [&] { calibration::loadCalibration(path); });
    } else if (starts("pcd_")) {
      expectOrdinary(name, "parsePcd", [&] { perception::parsePcd(text, path); });
    } else if (starts("csv_")) {
      expectOrdinary(name, "parseNumericCsv",
                     [&] { parseNumericCsv(text, path, {"kx", "ky", "kz", "rx", "ry", "rz"}, {"weight"}); });
      expectOrdinary(name, "readPairsCsv", [&] { calibration::readPairsCsv(path); });
    } else if (starts("configs_")) {
      expectOrdinary(name, "loadPerceptionConfig", [&] { perception::loadPerceptionConfig(path); });
      expectOrdinary(name, "loadMapConfig", [&] { mapping::loadMapConfig(path); });
      expectOrdinary(name, "loadArmCollisionConfig",
                     [&] { mapping::loadArmCollisionConfig(path, kinematics::Side::kRight); });
      expectOrdinary(name, "loadGraspConfig", [&] { grasp::loadGraspConfig(path); });
      expectOrdinary(name, "loadScene", [&] { perception::loadScene(path); });
    } else if (starts("joint_log_")) {
      expectOrdinary(name, "parseJointLog", [&] { calibration::parseJointLog(text, path); });
    } else if (starts("hsv_")) {
      expectOrdinary(name, "parseHsvRange", [&] { perception::parseHsvRange(text, path); });
    } else {
      ADD_FAILURE() << name << ": no target prefix (scenario_, calibration_, pcd_, csv_, configs_, joint_log_, hsv_)";
    }
  }
  EXPECT_GE(cases, 1);
}

}  // namespace
}  // namespace naograsp
