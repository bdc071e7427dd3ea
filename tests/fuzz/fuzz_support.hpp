#pragma once
// Shared by the fuzz targets: the bytes as a string, and a scratch file for loaders that take a path.
// Expected rejections (ConfigError, IoError) are fine; any other exception, crash, leak or sanitizer report
// is a finding.

#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <string>

#include "naograsp/core/error.hpp"

namespace naograsp::fuzz {

inline std::string asText(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

/// Writes the input to a per-process scratch file with the given extension and returns its path.
inline std::string scratchFile(const std::uint8_t* data, std::size_t size, const std::string& ext) {
  static const std::string path = "/tmp/naograsp_fuzz_" + std::to_string(::getpid()) + ext;
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f) {
    std::fwrite(data, 1, size, f);
    std::fclose(f);
  }
  return path;
}

}  // namespace naograsp::fuzz

/// Runs `body`, accepting the project's own input errors.
#define NAOGRASP_FUZZ_EXPECTED(body)      \
  try {                                   \
    body;                                 \
  } catch (const naograsp::ConfigError&) { \
  } catch (const naograsp::IoError&) {     \
  }
