#include "naograsp/core/output_set.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <vector>

#include "naograsp/core/atomic_file.hpp"
#include "naograsp/core/error.hpp"

namespace naograsp {
namespace fs = std::filesystem;

namespace {

std::string why() { return std::strerror(errno); }

void syncPath(const std::string& p, bool directory) {
  const int fd = ::open(p.c_str(), O_RDONLY | O_CLOEXEC | (directory ? O_DIRECTORY : 0));
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}

std::string parentOf(const std::string& p) {
  const fs::path d = fs::path(p).parent_path();
  return d.empty() ? std::string(".") : d.string();
}

// A hidden sibling of `dir` with `suffix`, within the 255-byte name limit.
std::string sibling(const std::string& dir, const std::string& suffix) {
  std::string name = fs::path(dir).filename().string();
  if (1 + name.size() + suffix.size() > 255) {
    char hex[24];
    std::snprintf(hex, sizeof hex, "~%016zx", std::hash<std::string>{}(name));
    name = name.substr(0, 160) + hex;
  }
  return (fs::path(parentOf(dir)) / ("." + name + suffix)).string();
}

// Exchanges two existing paths atomically; false where the file system or kernel cannot.
bool exchangePaths(const std::string& a, const std::string& b) {
#if defined(RENAME_EXCHANGE)
  if (::renameat2(AT_FDCWD, a.c_str(), AT_FDCWD, b.c_str(), RENAME_EXCHANGE) == 0) return true;
  if (errno != EINVAL && errno != ENOSYS && errno != ENOTSUP && errno != EOPNOTSUPP)
    throw IoError(b + ": cannot swap the new output folder in (" + why() + ")");
#else
  (void)a, (void)b;
#endif
  return false;
}

std::mutex g_alias_mutex;
std::vector<std::pair<std::string, std::string>> g_aliases;  // staging folder, target (kept for the process)

}  // namespace

std::string withPublishedPaths(const std::string& message) {
  std::lock_guard<std::mutex> lock(g_alias_mutex);
  std::string m = message;
  for (const auto& [from, to] : g_aliases)
    for (std::size_t p; (p = m.find(from)) != std::string::npos;) m.replace(p, from.size(), to);
  return m;
}

OutputFolder::OutputFolder(std::string dir, const std::string& command) : dir_(std::move(dir)) {
  while (dir_.size() > 1 && dir_.back() == '/') dir_.pop_back();
  if (dir_.empty()) throw IoError("output folder: empty path");
  const std::string base = fs::path(dir_).filename().string();
  if (base == "." || base == ".." || base.empty())
    throw IoError(dir_ + ": name the output folder itself (not '.' or '..')");
  const std::string parent = parentOf(dir_);
  ensureDirectory(parent);
  staging_ = sibling(dir_, ".naograsp-new");
  {
    std::lock_guard<std::mutex> lock(g_alias_mutex);
    g_aliases.emplace_back(staging_, dir_);
  }
  old_ = sibling(dir_, ".naograsp-old");
  lock_path_ = sibling(dir_, ".naograsp-lock");
  // The lock file is removed when the lock is released (releaseLock), so a lock taken on a file that was
  // unlinked meanwhile is no lock: it is taken again until the file locked is the one at the path.
  for (int attempt = 0;; ++attempt) {
    lock_fd_ = ::open(lock_path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd_ < 0) throw IoError(dir_ + ": cannot create the lock file " + lock_path_ + " (" + why() + ")");
    if (::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(lock_fd_);
      lock_fd_ = -1;
      throw IoError(dir_ + ": another naograsp run is writing this folder (lock " + lock_path_ + " is held)");
    }
    struct stat held {}, named {};
    if (::fstat(lock_fd_, &held) == 0 && ::stat(lock_path_.c_str(), &named) == 0 && held.st_dev == named.st_dev &&
        held.st_ino == named.st_ino)
      break;
    ::close(lock_fd_);
    lock_fd_ = -1;
    if (attempt == 100) throw IoError(dir_ + ": cannot take the lock " + lock_path_ + " (it keeps being replaced)");
  }
  // From here on a failure removes the staging folder if this run made it and releases the lock (and removes
  // its file) before it is reported.
  bool staged = false;
  try {
    // The target: absent, or a folder an earlier run published, or empty. Never a link, file or device.
    struct stat st {};
    if (::lstat(dir_.c_str(), &st) == 0) {
      std::string problem;
      if (S_ISLNK(st.st_mode)) problem = "exists and is a symbolic link; refusing to replace it with the output folder";
      else if (!S_ISDIR(st.st_mode)) problem = "exists and is not a folder";
      else if (!fs::exists(fs::path(dir_) / kMarker) && !fs::is_empty(dir_))
        problem = std::string("exists and holds files not written by naograsp (no ") + kMarker +
                  "); refusing to replace them: choose a new output folder or empty this one";
      if (!problem.empty()) throw IoError(dir_ + ": " + problem);
    }
    // Leftovers of a run that was killed (we hold the lock, so they are nobody's).
    std::error_code ec;
    fs::remove_all(staging_, ec);
    fs::remove_all(old_, ec);
    if (::mkdir(staging_.c_str(), 0755) != 0)
      throw IoError(dir_ + ": cannot create the staging folder " + staging_ + " (" + why() + ")");
    staged = true;
    // Flushed by commit() with the rest of the set (a run that fails never pays for it).
    writeFileSetAtomic(staging_, {{kMarker, "written by naograsp " + command + "\n"}}, FlushToDisk::kLater);
  } catch (...) {
    std::error_code ec;
    if (staged) fs::remove_all(staging_, ec);
    releaseLock();
    throw;
  }
}

OutputFolder::~OutputFolder() {
  std::error_code ec;
  if (!committed_) fs::remove_all(staging_, ec);
  releaseLock();
}

void OutputFolder::releaseLock() noexcept {
  if (lock_fd_ < 0) return;
  // Unlinked while still held: a run waiting on this file finds it is no longer the one at the path.
  ::unlink(lock_path_.c_str());
  ::close(lock_fd_);
  lock_fd_ = -1;
}

std::string OutputFolder::path(const std::string& name) const { return staging_ + "/" + name; }

std::string OutputFolder::folder(const std::string& name) const {
  const std::string p = path(name);
  ensureDirectory(p);
  return p;
}

void OutputFolder::commit() {
  if (committed_) return;
  // Every file to disk in batches of up to 256 open files (written with FlushToDisk::kLater, or flushed
  // already: then this costs nothing): the write-back of a whole batch is started before the first wait.
  // Then the folders' entries. A file that cannot be flushed stops the commit.
  std::error_code ec;
  std::vector<std::string> files, folders;
  for (const auto& e : fs::recursive_directory_iterator(staging_, ec)) {
    if (e.is_directory(ec)) folders.push_back(e.path().string());
    else if (e.is_regular_file(ec)) files.push_back(e.path().string());
  }
  for (std::size_t b0 = 0; b0 < files.size(); b0 += 256) {
    const std::size_t b1 = std::min(files.size(), b0 + 256);
    std::vector<int> fds;
    auto fail = [&](std::size_t k) {
      const std::string w = why();
      for (int fd : fds) ::close(fd);
      throw IoError(withPublishedPaths(files[k]) + ": cannot flush to disk (" + w + ")");
    };
    for (std::size_t k = b0; k < b1; ++k) {
      const int fd = ::open(files[k].c_str(), O_RDONLY | O_CLOEXEC);
      if (fd < 0) fail(k);
      fds.push_back(fd);
#if defined(__linux__)
      ::sync_file_range(fd, 0, 0, SYNC_FILE_RANGE_WRITE);
#endif
    }
    for (std::size_t k = b0; k < b1; ++k)
      if (::fsync(fds[k - b0]) != 0) fail(k);
    for (int fd : fds) ::close(fd);
  }
  for (const std::string& d : folders) syncPath(d, true);
  syncPath(staging_, true);
  struct stat st {};
  if (::lstat(dir_.c_str(), &st) == 0) {
    if (exchangePaths(staging_, dir_)) {
      fs::remove_all(staging_, ec);  // the previous set
    } else {
      if (std::rename(dir_.c_str(), old_.c_str()) != 0)
        throw IoError(dir_ + ": cannot move the previous output aside (" + why() + ")");
      if (std::rename(staging_.c_str(), dir_.c_str()) != 0) {
        const std::string w = why();
        std::rename(old_.c_str(), dir_.c_str());
        throw IoError(dir_ + ": cannot move the new output into place (" + w + ")");
      }
      fs::remove_all(old_, ec);
    }
  } else if (std::rename(staging_.c_str(), dir_.c_str()) != 0) {
    throw IoError(dir_ + ": cannot move the new output into place (" + why() + ")");
  }
  syncPath(parentOf(dir_), true);
  committed_ = true;
}

PendingFiles::~PendingFiles() {
  if (committed_) return;
  for (const auto& f : files_) std::remove(f.second.c_str());
}

std::string PendingFiles::reserve(const std::string& path) {
  checkOutputTarget(path);
  for (const auto& f : files_)
    if (f.first == path) throw IoError(path + ": written twice in one output set");
  return temporaryPathFor(path);
}

void PendingFiles::finish(const std::string& path, const std::string& tmp) {
  const int fd = ::open(tmp.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) fail(path, tmp);
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  if (!ok) fail(path, tmp);
  files_.emplace_back(path, tmp);
}

void PendingFiles::fail(const std::string& path, const std::string& tmp) {
  const std::string w = errno ? why() : "writer failed";
  std::remove(tmp.c_str());
  throw IoError(path + ": cannot write (" + w + ")");
}

void PendingFiles::write(const std::string& path, const std::string& contents) {
  writeVia(path, [&](const std::string& tmp) { return writeBytes(tmp, contents); });
}

void PendingFiles::commit() {
  for (const auto& f : files_)
    if (std::rename(f.second.c_str(), f.first.c_str()) != 0)
      throw IoError(f.first + ": cannot rename the temporary file into place (" + why() + ")");
  committed_ = true;
  std::vector<std::string> parents;  // each folder's entries flushed once
  for (const auto& f : files_) {
    std::string d = parentOf(f.first);
    if (std::find(parents.begin(), parents.end(), d) == parents.end()) parents.push_back(std::move(d));
  }
  for (const auto& d : parents) syncPath(d, true);
}

}  // namespace naograsp
