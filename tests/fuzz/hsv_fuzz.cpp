// Fuzzes the HSV range parser behind --target-hsv and the grasp config's target_hsv ("H1:H2,S1:S2,V1:V2").
#include "fuzz_support.hpp"
#include "naograsp/perception/pipeline.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  NAOGRASP_FUZZ_EXPECTED(naograsp::perception::parseHsvRange(naograsp::fuzz::asText(data, size), "fuzz"));
  return 0;
}
