#include "naograsp/core/atomic_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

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
  fs::path dir = fs::path(path).parent_path();
  if (dir.empty()) dir = ".";
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY);
  if (dfd >= 0) {
    ::fsync(dfd);
    ::close(dfd);
  }
}

}  // namespace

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
  std::ifstream in(path, std::ios::binary);
  if (!in) throw IoError(path + ": cannot open (" + std::strerror(errno) + ")");
  std::ostringstream ss;
  ss << in.rdbuf();
  if (in.bad()) throw IoError(path + ": read error");
  return ss.str();
}

}  // namespace naograsp
