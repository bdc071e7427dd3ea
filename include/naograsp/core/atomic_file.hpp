#pragma once
/// \file Crash-safe output: every file is written to a temporary name in the same folder, flushed to disk
/// and renamed over the target, so a reader never sees a half-written file and an interrupted run leaves
/// the previous version intact.

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace naograsp {

/// Writes `contents` to `path` (not atomically: for a temporary name); false on any failure.
bool writeBytes(const std::string& path, const std::string& contents);

/// Writes `contents` to `path` atomically. Throws IoError naming the path on failure.
void writeFileAtomic(const std::string& path, const std::string& contents);

/// For writers that need a path of their own (PCL, OpenCV, OctoMap): calls `write(tmp_path)`, which must
/// create the file at tmp_path (returning false or throwing on failure), then fsyncs and renames it to
/// `path`. On failure the temporary file is removed and IoError is thrown; `path` is untouched.
void writeAtomicVia(const std::string& path, const std::function<bool(const std::string& tmp_path)>& write);

/// One file of an output set: its name inside the set's folder and its bytes.
struct NamedFile {
  std::string name;
  std::string contents;
};

/// Writes `files` into folder `dir` (created with its parents if missing) as one crash-safe set, with one
/// folder sync instead of one per file: every file is written to its temporary name (temporaryPathFor),
/// all are flushed to disk together, then renamed into place in the given order (so the last one, e.g. a
/// report, marks the set complete) and the folder is synced once (its parent too when `dir` was created).
/// A reader sees each file complete, or its earlier version; a process killed before the renames leaves
/// only temporaries. On failure the temporaries are removed and IoError names the file; files already
/// renamed stay (they are complete).
/// FlushToDisk::kLater skips the flush (and the folder syncs): for files inside an OutputFolder's staging
/// folder, whose commit() flushes every file of the set in one batch before publishing it. The renames stay,
/// so a reader of the staging folder still never sees a partial file.
enum class FlushToDisk { kNow, kLater };
void writeFileSetAtomic(const std::string& dir, const std::vector<NamedFile>& files,
                        FlushToDisk flush = FlushToDisk::kNow);

/// Throws IoError unless `path` is absent or a regular file: an output never replaces a symbolic link, a
/// device node (/dev/stdout), a FIFO or a folder (renaming over it would delete it).
void checkOutputTarget(const std::string& path);

/// The temporary name used for `path`: same folder, hidden, with the process id and the original
/// extension kept last (some writers choose the format from it), e.g. `dir/.name.tmp1234.pcd`.
std::string temporaryPathFor(const std::string& path);

/// Creates `dir` and its parents if missing. Throws IoError if it cannot, or if it exists as a file.
void ensureDirectory(const std::string& dir);

/// Reads a whole input file (checkInputFile first). Throws IoError "<path>: cannot open (reason)" if missing
/// or unreadable.
std::string readFile(const std::string& path);

/// Checks that `path` is an input we may read: it exists (a symlink loop is named as such), is a regular
/// file (a directory, FIFO, device or socket is refused: reading /dev/zero or a pipe would never end) and
/// is at most maxInputBytes(). Returns its size. Throws IoError naming the path and the problem.
std::uint64_t checkInputFile(const std::string& path);

/// Why `path` cannot be looked at ("no such file or folder", "cannot open (a symbolic link loop)",
/// "cannot open (Permission denied)"), or "" when it can.
std::string statProblem(const std::string& path);

/// The largest input file read (bytes): NAOGRASP_MAX_INPUT_BYTES if set to a positive integer, else 4 GiB.
std::uint64_t maxInputBytes();

}  // namespace naograsp
