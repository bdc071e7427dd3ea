// A user's program linking every module through naograsp::workflow (the installed package's full link
// closure: Ceres, FCL, OctoMap, PCL, OpenCV): a calibration from common points, then a whole grasp run.
// Usage: naograsp_consumer_all PAIRS.csv CAPTURE.pcd CALIB.yaml GRASP.yaml. Exit 0 when both succeed and the
// trajectory passed its checks.
#include <iostream>
#include <string>

#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/calibration/similarity.hpp"
#include "naograsp/grasp/grasp_config.hpp"
#include "naograsp/perception/pcd_io.hpp"
#include "naograsp/workflow/grasp_run.hpp"

int main(int argc, char** argv) {
  using namespace naograsp;
  if (argc != 5) {
    std::cerr << "usage: naograsp_consumer_all PAIRS.csv CAPTURE.pcd CALIB.yaml GRASP.yaml\n";
    return 2;
  }
  const auto calib = calibration::calibrate(calibration::readPairsCsv(argv[1]));
  if (!calib || !calib->accepted) {
    std::cerr << argv[1] << ": calibration failed: " << calib.message() << "\n";
    return 1;
  }
  std::cout << "calibration RMS " << 1e3 * calib->residuals.rms_m << " mm\n";
  const auto run = workflow::runGrasp(perception::loadPcd(argv[2]), calibration::loadCalibration(argv[3]),
                                      grasp::loadGraspConfig(argv[4]));
  if (!run || !run->check.ok()) {
    std::cerr << argv[2] << ": grasp run failed: " << (run ? run->check.first_problem : run.message()) << "\n";
    return 1;
  }
  std::cout << "grasp run: " << run->trajectory.size() << " keyframes, " << run->trajectory.duration() << " s\n";
  return 0;
}
