// Fuzzes the strict numeric CSV reader behind the pairs (calibration) and joint-log files.
#include "fuzz_support.hpp"
#include "naograsp/core/csv.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text = naograsp::fuzz::asText(data, size);
  NAOGRASP_FUZZ_EXPECTED(naograsp::parseNumericCsv(text, "fuzz.csv", {"kx", "ky", "kz", "rx", "ry", "rz"}, {"weight"}));
  return 0;
}
