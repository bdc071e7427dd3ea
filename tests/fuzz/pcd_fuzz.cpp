// Fuzzes our PCD reader: header checks, field mapping, ascii / binary / binary_compressed (LZF) bodies.
#include "fuzz_support.hpp"
#include "naograsp/perception/pcd_io.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  NAOGRASP_FUZZ_EXPECTED(naograsp::perception::parsePcd(naograsp::fuzz::asText(data, size), "fuzz.pcd"));
  return 0;
}
