#pragma once
/// \file A run's outputs as one set, published whole or not at all (after the write-to-temporary-and-rename
/// pattern of atomic_file.hpp, one level up).
///
/// OutputFolder: every file of the run is written into a staging folder beside the target; commit() swaps it
/// in for the target in one step (renameat2 RENAME_EXCHANGE; two renames where the file system cannot
/// exchange) and deletes the previous set, so stale files of an earlier run never sit beside new ones. A
/// run that fails, is interrupted or is killed leaves the previous set as it was. A lock file beside the
/// target refuses a second writer while one holds the folder. An existing target is replaced only when a
/// naograsp run wrote it (it holds the marker file) or it is empty.
///
/// PendingFiles: the same for a few files side by side (a map's .bt and .json): each is written in full to
/// a temporary name first, and all are renamed into place only when every write succeeded.

#include <string>
#include <utility>
#include <vector>

namespace naograsp {

class OutputFolder {
 public:
  /// Name of the marker file in every published folder.
  static constexpr const char* kMarker = ".naograsp-output";

  /// Takes the lock and prepares an empty staging folder for `dir`. `command` goes into the marker. Throws
  /// IoError naming `dir` if it is not a folder, holds files not written by naograsp, or another run is
  /// writing it (or the parent folder is not writable).
  OutputFolder(std::string dir, const std::string& command);
  ~OutputFolder();  ///< Not committed: the staging folder is removed, the target untouched. Releases the lock
                   ///< and removes its file (.NAME.naograsp-lock beside the folder).
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// Where to write `name` (a file name, or "sub/name" below a folder made with folder()).
  std::string path(const std::string& name) const;
  /// Creates the sub-folder `name` in the staging folder and returns its path.
  std::string folder(const std::string& name) const;
  /// The staging folder itself.
  const std::string& staging() const { return staging_; }
  /// The published folder.
  const std::string& target() const { return dir_; }

  /// Publishes the set: flushes the staging folder's entries to disk, swaps it in for the target and
  /// removes the previous set. Throws IoError if it cannot (the target is then as it was).
  void commit();

 private:
  void releaseLock() noexcept;  ///< Removes the lock file and releases the lock (no-op when not held).
  std::string dir_, staging_, old_, lock_path_;
  int lock_fd_ = -1;
  bool committed_ = false;
};

/// `message` with every staging folder path of this process's OutputFolders written as its target's
/// path, for messages a user reads (a write error names "out/plan.png", not the hidden staging folder).
std::string withPublishedPaths(const std::string& message);

class PendingFiles {
 public:
  PendingFiles() = default;
  ~PendingFiles();  ///< Not committed: every temporary file is removed, the targets untouched.
  PendingFiles(const PendingFiles&) = delete;
  PendingFiles& operator=(const PendingFiles&) = delete;

  /// Writes `contents` for `path` to its temporary name now (checked and flushed to disk).
  void write(const std::string& path, const std::string& contents);
  /// As write(), for writers that need a path of their own: `write(tmp)` creates the file at tmp.
  template <class F>
  void writeVia(const std::string& path, F&& writer) {
    const std::string tmp = reserve(path);
    if (!writer(tmp)) fail(path, tmp);
    finish(path, tmp);
  }
  /// Renames every file into place (all writes are complete by now: only renames remain).
  void commit();

 private:
  std::string reserve(const std::string& path);
  void finish(const std::string& path, const std::string& tmp);
  [[noreturn]] void fail(const std::string& path, const std::string& tmp);
  std::vector<std::pair<std::string, std::string>> files_;  // target, temporary
  bool committed_ = false;
};

}  // namespace naograsp
