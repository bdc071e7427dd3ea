// Fuzzes the planning scenario YAML loader (dimensions, polygons, bounds, unknown keys).
#include "fuzz_support.hpp"
#include "naograsp/planning/scenario.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  NAOGRASP_FUZZ_EXPECTED(naograsp::planning::parseScenario(naograsp::fuzz::asText(data, size), "fuzz.yaml"));
  return 0;
}
