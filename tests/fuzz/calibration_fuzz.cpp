// Fuzzes the calibration file loader (T_torso_camera and its report sections) and the consumers' check of
// it (accepted flag, plausible scale): only ConfigError / IoError may come out.
#include "fuzz_support.hpp"
#include "naograsp/calibration/similarity.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string path = naograsp::fuzz::scratchFile(data, size, ".yaml");
  NAOGRASP_FUZZ_EXPECTED(naograsp::calibration::loadCalibration(path));
  NAOGRASP_FUZZ_EXPECTED(naograsp::calibration::loadUsableCalibration(path, false, "override"));
  return 0;
}
