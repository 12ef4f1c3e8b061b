#include "omnidist/core/atomic_file.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "omnidist/core/error.hpp"
#include "omnidist/core/fault.hpp"
#include "omnidist/core/text.hpp"

namespace fs = std::filesystem;

namespace omnidist {

namespace {
void fsync_path(const std::string& p, bool dir) {
  int fd = ::open(p.c_str(), dir ? O_RDONLY | O_DIRECTORY : O_RDONLY);
  if (fd < 0) return;
  ::fsync(fd);
  ::close(fd);
}
// disk_full fault: half the bytes land in the temporary file, then the write
// fails as it would on a full disk.
void fault_point_half_write(std::ofstream& f, const std::string& bytes, const std::string& path) {
  try {
    fault_point("disk_full", path);
  } catch (...) {
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size() / 2));
    f.flush();
    throw;
  }
}
std::string tmp_name(const std::string& path) {
  return path + ".tmp." + std::to_string(::getpid());
}
}  // namespace

void make_dirs(const std::string& path) {
  if (path.empty()) return;
  std::error_code ec;
  fs::create_directories(path, ec);
  if (ec) throw InputError(path, 0, "cannot create folder: " + ec.message());
}

void write_atomic_via(const std::string& path, const std::function<void(const std::string&)>& write) {
  fs::path target(path);
  if (target.has_parent_path()) make_dirs(target.parent_path().string());
  const std::string tmp = tmp_name(path);
  try {
    write(tmp);
  } catch (...) {
    std::error_code ec;
    fs::remove(tmp, ec);
    throw;
  }
  fsync_path(tmp, false);
  fault_point("before_rename", path);
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::string err = std::strerror(errno);
    std::error_code ec;
    fs::remove(tmp, ec);
    throw InputError(path, 0, "cannot rename temporary file into place: " + err);
  }
  fault_point("after_rename", path);
  fsync_path(target.has_parent_path() ? target.parent_path().string() : ".", true);
}

void write_file_atomic(const std::string& path, const std::string& bytes) {
  write_atomic_via(path, [&](const std::string& tmp) {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw InputError(tmp, 0, "cannot open for writing");
    fault_point_half_write(f, bytes, path);
    f.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    f.flush();
    if (!f) throw InputError(tmp, 0, "write failed (disk full?)");
  });
}

std::string read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw InputError(path, 0, "cannot open file");
  std::ostringstream ss;
  ss << f.rdbuf();
  return strip_utf8_bom(ss.str());
}

}  // namespace omnidist
