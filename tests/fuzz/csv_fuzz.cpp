// Fuzzes the strict numeric CSV reader, and the pairs file on top of it (weights, degeneracy checks), as
// `naograsp calibrate --pairs` reads it.
#include "fuzz_support.hpp"
#include "naograsp/calibration/calibrate.hpp"
#include "naograsp/core/csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = naograsp::fuzz::asText(data, size);
  NAOGRASP_FUZZ_EXPECTED(naograsp::parseNumericCsv(text, "fuzz.csv", {"kx", "ky", "kz", "rx", "ry", "rz"}, {"weight"}));
  NAOGRASP_FUZZ_EXPECTED(naograsp::calibration::readPairsCsv(naograsp::fuzz::scratchFile(data, size, ".csv")));
  return 0;
}
