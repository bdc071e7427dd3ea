// Inputs the fuzzers once crashed on (tests/fuzz/regressions/<target>_*.{yaml,csv,pcd}): each must now be
// accepted or rejected with the project's own ConfigError / IoError, never anything else.
#include <gtest/gtest.h>

#include <filesystem>

#include "naograsp/calibration/similarity.hpp"
#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/csv.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/planning/scenario.hpp"
#include "test_support.hpp"

namespace naograsp {
namespace {

namespace fs = std::filesystem;

TEST(FuzzRegressions, EveryRecordedCrashIsNowAnOrdinaryOutcome) {
  const fs::path dir = fs::path(test::sourceDir()) / "tests/fuzz/regressions";
  int cases = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    const std::string path = e.path().string();
    const std::string text = readFile(path);
    ++cases;
    try {
      if (name.rfind("scenario_", 0) == 0) {
        planning::parseScenario(text, path);
      } else if (name.rfind("calibration_", 0) == 0) {
        calibration::loadCalibration(path);
      } else if (name.rfind("pcd_", 0) == 0) {
        perception::parsePcd(text, path);
      } else if (name.rfind("csv_", 0) == 0) {
        parseNumericCsv(text, path, {"kx", "ky", "kz", "rx", "ry", "rz"}, {"weight"});
      } else {
        ADD_FAILURE() << name << ": no target prefix (scenario_, calibration_, pcd_, csv_)";
      }
    } catch (const ConfigError&) {
    } catch (const IoError&) {
    } catch (const std::exception& ex) {
      ADD_FAILURE() << name << ": escaped as " << typeid(ex).name() << ": " << ex.what();
    }
  }
  EXPECT_GE(cases, 1);
}

}  // namespace
}  // namespace naograsp
