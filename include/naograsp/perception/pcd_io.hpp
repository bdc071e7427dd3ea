#pragma once
/// \file Our own PCD reader and writer (PCD v0.7, as PCL writes it), with strict header checks: the file is
/// untrusted input, so a truncated file, a lying header or an unknown encoding gives an IoError that names
/// the file, never a crash or an allocation larger than the file can justify.

#include <string>

#include "naograsp/core/enum_names.hpp"
#include "naograsp/perception/cloud.hpp"

namespace naograsp::perception {

/// PCD data encodings.
enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };
inline constexpr EnumName<PcdEncoding> kPcdEncodingNames[] = {{PcdEncoding::kAscii, "ascii"}, {PcdEncoding::kBinary, "binary"}, {PcdEncoding::kBinaryCompressed, "binary_compressed"}};
constexpr const auto& enumNames(PcdEncoding) { return kPcdEncodingNames; }

/// Reads a PCD file with DATA ascii, binary or binary_compressed (LZF) and fields x y z (F4) plus optionally
/// rgb (packed float or U4), rgba (U4) and label (U4/I4); any other field is read over and dropped.
/// Organized clouds keep their width x height. Throws IoError "<path>: <what>" on any defect.
Cloud loadPcd(const std::string& path);
/// As loadPcd, from bytes already in memory; `source` names them in messages (used by the fuzzer).
Cloud parsePcd(const std::string& bytes, const std::string& source);

/// Writes `cloud` (fields x y z [rgba] [label]) atomically to `path`. Binary or binary_compressed (ascii
/// is accepted too, for small fixtures). Throws IoError on failure; `path` is then untouched.
void savePcd(const std::string& path, const Cloud& cloud, PcdEncoding encoding = PcdEncoding::kBinaryCompressed);
/// The bytes savePcd would write.
std::string encodePcd(const Cloud& cloud, PcdEncoding encoding);

}  // namespace naograsp::perception
