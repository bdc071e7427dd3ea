#include "naograsp/core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdlib>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "naograsp/core/budget.hpp"
#include "naograsp/core/error.hpp"

namespace naograsp {
namespace fs = std::filesystem;

namespace {
const char* kindOf(mode_t m) {
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO (named pipe)";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a regular file";
}
}  // namespace


std::string temporaryPathFor(const std::string& path) {
  const fs::path p(path);
  std::string ext = p.extension().string();
  std::string stem = p.stem().string();
  const fs::path dir = p.parent_path();
  const std::string tag = ".tmp" + std::to_string(::getpid());
  // A legal name of up to 255 bytes must still get a legal temporary name: a long stem is cut and a hash of
  // the whole name keeps two long names with one beginning apart.
  if (ext.size() > 16) stem += ext, ext.clear();
  if (1 + stem.size() + tag.size() + ext.size() > 255) {
    const std::size_t h = std::hash<std::string>{}(p.filename().string());
    char hex[24];
    std::snprintf(hex, sizeof hex, "~%016zx", h);
    stem = stem.substr(0, 160) + hex;
  }
  return (dir / ("." + stem + tag + ext)).string();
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

void writeFileSetAtomic(const std::string& dir, const std::vector<NamedFile>& files, FlushToDisk flush) {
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
  const bool now = flush == FlushToDisk::kNow;
#if defined(__linux__)
  // Start the write-back of every file at once, so that the flushes below wait for one batch of I/O rather
  // than one file after another.
  if (now)
    for (const Pending& p : pending) ::sync_file_range(p.fd, 0, 0, SYNC_FILE_RANGE_WRITE);
#endif
  for (Pending& p : pending) {
    if (now && ::fsync(p.fd) != 0) failWith(p.path, "cannot flush to disk");
    if (::close(p.fd) != 0) {
      p.fd = -1;
      failWith(p.path, "cannot write");
    }
    p.fd = -1;
  }
  for (; renamed < pending.size(); ++renamed)
    if (std::rename(pending[renamed].tmp.c_str(), pending[renamed].path.c_str()) != 0)
      failWith(pending[renamed].path, "cannot rename temporary file into place");
  if (!now) return;
  syncDirectory(dir);
  if (!existed) syncDirectory(fs::path(dir).parent_path());
}

bool writeBytes(const std::string& path, const std::string& contents) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return false;
  out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
  out.flush();
  return static_cast<bool>(out);
}

void writeFileAtomic(const std::string& path, const std::string& contents) {
  writeAtomicVia(path, [&](const std::string& tmp) { return writeBytes(tmp, contents); });
}

void checkOutputTarget(const std::string& path) {
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw IoError(path + ": exists and is " + (S_ISLNK(st.st_mode) ? std::string("a symbolic link") : kindOf(st.st_mode)) +
                  "; refusing to replace it with an output file");
}

void writeAtomicVia(const std::string& path, const std::function<bool(const std::string&)>& write) {
  // Only a regular file is ever replaced: renaming over a symbolic link, a device node (/dev/stdout) or a
  // FIFO would delete it.
  checkOutputTarget(path);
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

std::uint64_t maxInputBytes() {
  return envBytes("NAOGRASP_MAX_INPUT_BYTES", std::uint64_t(4) << 30);  // far above any capture (~5-10 MB)
}

std::string statProblem(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) return "";
  const int e = errno;
  if (e == ELOOP) return "cannot open (a symbolic link loop)";
  if (e == ENOENT) return "no such file or folder";
  return std::string("cannot open (") + std::strerror(e) + ")";
}

std::uint64_t checkInputFile(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) throw IoError(path + ": " + statProblem(path));
  if (!S_ISREG(st.st_mode)) throw IoError(path + ": is " + kindOf(st.st_mode) + ", expected a regular file");
  const std::uint64_t size = std::uint64_t(st.st_size);
  if (size > maxInputBytes())
    throw IoError(path + ": is " + std::to_string(size) + " bytes, above the input limit of " +
                  std::to_string(maxInputBytes()) + " bytes (NAOGRASP_MAX_INPUT_BYTES)");
  return size;
}

std::string readFile(const std::string& path) {
  const std::uint64_t size = checkInputFile(path);
  // O_NONBLOCK: a file swapped for a FIFO between the check and the open cannot block us.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw IoError(path + ": cannot open (" + std::strerror(errno) + ")");
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw IoError(path + ": is " + kindOf(st.st_mode) + ", expected a regular file");
  }
  // Read to the end, not to the size stat gave: /proc files say 0, and a file may grow while we read (up
  // to the limit).
  std::string out;
  out.resize(std::size_t(size) + 1);
  std::size_t got = 0;
  const std::uint64_t limit = maxInputBytes();
  for (;;) {
    if (got == out.size()) {
      if (got > limit) {
        ::close(fd);
        throw IoError(path + ": grew above the input limit of " + std::to_string(limit) + " bytes while being read");
      }
      out.resize(std::max<std::size_t>(2 * out.size(), 4096));
    }
    const ssize_t n = ::read(fd, &out[got], out.size() - got);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      const std::string why = std::strerror(errno);
      ::close(fd);
      throw IoError(path + ": read error (" + why + ")");
    }
    if (n == 0) break;
    got += std::size_t(n);
  }
  ::close(fd);
  out.resize(got);
  return out;
}

}  // namespace naograsp
