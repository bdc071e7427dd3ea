#include "naograsp/core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <algorithm>

#include "naograsp/core/error.hpp"

namespace naograsp {
namespace fs = std::filesystem;

std::string temporaryPathFor(const std::string& path) {
  const fs::path p(path);
  const std::string ext = p.extension().string();
  const std::string stem = p.stem().string();
  const fs::path dir = p.parent_path();
  return (dir / ("." + stem + ".tmp" + std::to_string(::getpid()) + ext)).string();
}

namespace {

void syncDirectory(const fs::path& dir);

// Flushes the file's data to disk so that the rename below never exposes an empty or partial file after a
// power loss; then renames (atomic within one file system) and syncs the folder entry.
void syncAndRename(const std::string& tmp, const std::string& path) {
  const int fd = ::open(tmp.c_str(), O_RDONLY);
  if (fd < 0) throw IoError(path + ": cannot reopen temporary file " + tmp + " (" + std::strerror(errno) + ")");
  const bool synced = ::fsync(fd) == 0;
  ::close(fd);
  if (!synced) {
    std::remove(tmp.c_str());
    throw IoError(path + ": cannot flush to disk (" + std::strerror(errno) + ")");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    throw IoError(path + ": cannot rename temporary file into place (" + why + ")");
  }
  syncDirectory(fs::path(path).parent_path());
}

/// Flushes a folder's entries (renames, creations) to disk; best effort, as before.
void syncDirectory(const fs::path& dir_in) {
  const fs::path dir = dir_in.empty() ? fs::path(".") : dir_in;
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

/// Writes all of `data` to `fd`, retrying short writes and EINTR.
bool writeAll(int fd, const char* data, std::size_t size) {
  while (size > 0) {
    const ssize_t n = ::write(fd, data, size);
    if (n < 0) {
      if (errno == EINTR) continue;
      return false;
    }
    data += n;
    size -= std::size_t(n);
  }
  return true;
}

}  // namespace

void writeFileSetAtomic(const std::string& dir, const std::vector<NamedFile>& files) {
  std::error_code ec;
  const bool existed = fs::is_directory(dir, ec);
  ensureDirectory(dir);
  struct Pending {
    std::string tmp, path;
    int fd = -1;
  };
  std::vector<Pending> pending;
  pending.reserve(files.size());
  // Until every file is in place: on any failure, close and remove the temporaries not yet renamed.
  std::size_t renamed = 0;
  auto cleanUp = [&] {
    for (std::size_t k = renamed; k < pending.size(); ++k) {
      if (pending[k].fd >= 0) ::close(pending[k].fd);
      pending[k].fd = -1;
      std::remove(pending[k].tmp.c_str());
    }
  };
  auto failWith = [&](const std::string& path, const std::string& what) {
    const std::string why = std::strerror(errno);
    cleanUp();
    throw IoError(path + ": " + what + " (" + why + ")");
  };
  for (const NamedFile& f : files) {
    Pending p;
    p.path = (fs::path(dir) / f.name).string();
    p.tmp = temporaryPathFor(p.path);
    p.fd = ::open(p.tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0666);
    const int fd = p.fd;
    pending.push_back(std::move(p));
    if (fd < 0) failWith(pending.back().path, "cannot write");
    if (!writeAll(fd, f.contents.data(), f.contents.size())) failWith(pending.back().path, "cannot write");
  }
#if defined(__linux__)
  // Start the write-back of every file at once, so that the flushes below wait for one batch of I/O rather
  // than one file after another.
  for (const Pending& p : pending) ::sync_file_range(p.fd, 0, 0, SYNC_FILE_RANGE_WRITE);
#endif
  for (Pending& p : pending) {
    if (::fsync(p.fd) != 0) failWith(p.path, "cannot flush to disk");
    ::close(p.fd);
    p.fd = -1;
  }
  for (; renamed < pending.size(); ++renamed)
    if (std::rename(pending[renamed].tmp.c_str(), pending[renamed].path.c_str()) != 0)
      failWith(pending[renamed].path, "cannot rename temporary file into place");
  syncDirectory(dir);
  if (!existed) syncDirectory(fs::path(dir).parent_path());
}

void writeFileAtomic(const std::string& path, const std::string& contents) {
  writeAtomicVia(path, [&](const std::string& tmp) {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return false;
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    return static_cast<bool>(out);
  });
}

void writeAtomicVia(const std::string& path, const std::function<bool(const std::string&)>& write) {
  const std::string tmp = temporaryPathFor(path);
  bool ok = false;
  try {
    ok = write(tmp);
  } catch (...) {
    std::remove(tmp.c_str());
    throw;
  }
  if (!ok || !fs::exists(tmp)) {
    std::remove(tmp.c_str());
    throw IoError(path + ": cannot write (" + (errno ? std::strerror(errno) : "writer failed") + ")");
  }
  syncAndRename(tmp, path);
}

void ensureDirectory(const std::string& dir) {
  if (dir.empty()) return;
  std::error_code ec;
  if (fs::exists(dir, ec)) {
    if (!fs::is_directory(dir, ec)) throw IoError(dir + ": exists and is not a directory");
    return;
  }
  fs::create_directories(dir, ec);
  if (ec) throw IoError(dir + ": cannot create directory (" + ec.message() + ")");
}

std::string readFile(const std::string& path) {
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw IoError(path + ": is a directory, expected a file");
  // One read of the whole file into a buffer of its size (a stream's rdbuf copy reads 8 KiB at a time
  // into a growing buffer, several copies of a 2 MB capture).
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw IoError(path + ": cannot open (" + std::strerror(errno) + ")");
  struct stat st {};
  std::string out;
  if (::fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) out.resize(std::size_t(st.st_size));
  std::size_t have = 0;
  auto fail = [&] {
    const std::string why = std::strerror(errno);
    ::close(fd);
    throw IoError(path + ": read error (" + why + ")");
  };
  for (;;) {
    ssize_t n;
    if (have < out.size()) {
      n = ::read(fd, &out[have], out.size() - have);
      if (n > 0) have += std::size_t(n);
    } else {  // the size fstat gave is read (or unknown): anything more is appended
      char more[1 << 14];
      n = ::read(fd, more, sizeof more);
      if (n > 0) out.append(more, std::size_t(n)), have += std::size_t(n);
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail();
    if (n == 0) break;
  }
  ::close(fd);
  out.resize(have);
  return out;
}

}  // namespace naograsp
