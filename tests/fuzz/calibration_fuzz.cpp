// Fuzzes the calibration file loader (T_torso_camera and its report sections).
#include "fuzz_support.hpp"
#include "naograsp/calibration/similarity.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  NAOGRASP_FUZZ_EXPECTED(naograsp::calibration::loadCalibration(naograsp::fuzz::scratchFile(data, size, ".yaml")));
  return 0;
}
