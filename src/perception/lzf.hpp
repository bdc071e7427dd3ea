#pragma once
// LZF, the compression of PCD's binary_compressed data (private to the perception module; the tests and the
// fuzzer include it directly).
#include <cstddef>
#include <string>

namespace naograsp::perception::detail {

/// LZF (liblzf format, as PCL uses). Decompresses into exactly `out_size` bytes or returns false.
bool lzfDecompress(const unsigned char* in, std::size_t in_size, unsigned char* out, std::size_t out_size);
/// Compresses `in`; output is liblzf-compatible.
std::string lzfCompress(const unsigned char* in, std::size_t in_size);

}  // namespace naograsp::perception::detail
