#include "engine/durable.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>

namespace imr::engine {

void sync_fd(int fd, const std::filesystem::path& what) {
  int rc;
  do rc = ::fsync(fd);
  while (rc != 0 && errno == EINTR);
  if (rc != 0) throw std::runtime_error("cannot sync " + what.string() + " to disk: " + std::strerror(errno));
}

void sync_path(const std::filesystem::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot sync " + path.string() + " to disk: " + std::strerror(errno));
  try {
    sync_fd(fd, path);
  } catch (...) {
    ::close(fd);
    throw;
  }
  ::close(fd);
}

void sync_parent(const std::filesystem::path& file) {
  const std::filesystem::path dir = file.parent_path();
  sync_path(dir.empty() ? std::filesystem::path(".") : dir);
}

}  // namespace imr::engine

namespace imr::engine {

namespace {

// The PID that holds a flock on the inode, from /proc/locks ("1: FLOCK
// ADVISORY WRITE 1234 08:01:5678 0 EOF"); 0 when not found.
long lock_holder(ino_t inode) {
  std::ifstream in("/proc/locks");
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream s(line);
    std::string id, kind, mode, rw, dev_ino;
    long pid = 0;
    if (!(s >> id >> kind >> mode >> rw >> pid >> dev_ino) || kind != "FLOCK") continue;
    const std::size_t colon = dev_ino.rfind(':');
    if (colon != std::string::npos && std::strtoull(dev_ino.c_str() + colon + 1, nullptr, 10) == inode) return pid;
  }
  return 0;
}

}  // namespace

void lock_output_dir(const std::filesystem::path& dir) {
  std::error_code ec;
  if (std::filesystem::exists(dir, ec) && !std::filesystem::is_directory(dir, ec)) return;
  std::filesystem::create_directories(dir);
  const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("cannot open " + dir.string() + ": " + std::strerror(errno));
  int rc;
  do rc = ::flock(fd, LOCK_EX | LOCK_NB);
  while (rc != 0 && errno == EINTR);
  if (rc != 0) {
    const int err = errno;
    struct stat st {};
    const long pid = ::fstat(fd, &st) == 0 ? lock_holder(st.st_ino) : 0;
    ::close(fd);
    if (err == EWOULDBLOCK)
      throw std::runtime_error(dir.string() + " is being written by another imrobust" +
                               (pid > 0 ? " (pid " + std::to_string(pid) + ")" : std::string()) +
                               ": one writer per directory; wait for it, stop it, or give another --out");
    throw std::runtime_error("cannot lock " + dir.string() + ": " + std::strerror(err));
  }
  // Held for the process's life: the descriptor is never closed.
}

}  // namespace imr::engine
