#pragma once
/// \file Crash-safe output: every file is written to a temporary name in the same folder, flushed to disk
/// and renamed over the target, so a reader never sees a half-written file and an interrupted run leaves
/// the previous version intact.

#include <functional>
#include <string>

namespace naograsp {

/// Writes `contents` to `path` atomically. Throws IoError naming the path on failure.
void writeFileAtomic(const std::string& path, const std::string& contents);

/// For writers that need a path of their own (PCL, OpenCV, OctoMap): calls `write(tmp_path)`, which must
/// create the file at tmp_path (returning false or throwing on failure), then fsyncs and renames it to
/// `path`. On failure the temporary file is removed and IoError is thrown; `path` is untouched.
void writeAtomicVia(const std::string& path, const std::function<bool(const std::string& tmp_path)>& write);

/// The temporary name used for `path`: same folder, hidden, with the process id and the original
/// extension kept last (some writers choose the format from it), e.g. `dir/.name.tmp1234.pcd`.
std::string temporaryPathFor(const std::string& path);

/// Creates `dir` and its parents if missing. Throws IoError if it cannot, or if it exists as a file.
void ensureDirectory(const std::string& dir);

/// Reads a whole file. Throws IoError "<path>: cannot open (reason)" if missing or unreadable.
std::string readFile(const std::string& path);

}  // namespace naograsp
