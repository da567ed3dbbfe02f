#include "state_dir.h"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <vector>

namespace ase::server {

namespace fs = std::filesystem;

namespace {

std::string errno_text(int e) {
  std::string s = std::strerror(e);
  if (e == EROFS) s += " (a read-only mount)";
  if (e == EACCES || e == EPERM) s += " (asered runs as uid " + std::to_string(getuid()) + ")";
  if (e == ENOSPC) s += " (the disk is full)";
  return s;
}

// What the lock file says of its holder: "pid 123 id asered-x".
std::string holder_of(int fd) {
  char buf[512] = {0};
  const ssize_t n = pread(fd, buf, sizeof buf - 1, 0);
  std::string s = n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
  while (!s.empty() && (s.back() == '\n' || s.back() == '\0')) s.pop_back();
  return s.empty() ? "a process that has not yet written its pid" : s;
}

}  // namespace

StateDirLock::StateDirLock(const std::string& dir) : dir_(dir), path_((fs::path(dir) / "asered.lock").string()) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (ec) {
    throw StateDirUnusable("state directory " + dir_ + " cannot be created: " + errno_text(ec.value()));
  }
  if (!fs::is_directory(dir_, ec)) throw StateDirUnusable("state directory " + dir_ + " is not a directory");
  if (access(dir_.c_str(), W_OK | X_OK) != 0) {
    throw StateDirUnusable("state directory " + dir_ + " is not writable: " + errno_text(errno) +
                           "; give asered's user write access to it, or choose another --state-dir");
  }
  fd_ = open(path_.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd_ < 0) {
    const int e = errno;
    throw StateDirUnusable("state directory " + dir_ + ": cannot open its lock file " + path_ + ": " + errno_text(e));
  }
  if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
    const int e = errno;
    const std::string holder = holder_of(fd_);
    close(fd_);
    fd_ = -1;
    if (e == EWOULDBLOCK) {
      throw StateDirInUse("state directory " + dir_ + " is in use by another asered (" + holder +
                          ", lock file " + path_ + "); each server needs its own --state-dir");
    }
    throw StateDirUnusable("state directory " + dir_ + ": cannot lock " + path_ + ": " + errno_text(e));
  }
  set_holder("");
}

StateDirLock::~StateDirLock() {
  if (fd_ >= 0) close(fd_);  // releases the lock
}

void StateDirLock::set_holder(const std::string& server_id) {
  std::string text = "pid " + std::to_string(getpid());
  if (!server_id.empty()) text += " id " + server_id;
  text += "\n";
  if (ftruncate(fd_, 0) != 0 || pwrite(fd_, text.data(), text.size(), 0) != static_cast<ssize_t>(text.size())) {
    const int e = errno;
    throw StateDirUnusable("state directory " + dir_ + ": cannot write its lock file " + path_ + ": " +
                           errno_text(e));
  }
}

SpaceReserve::SpaceReserve(const std::string& dir, uint64_t bytes)
    : path_((fs::path(dir) / "asered.reserve").string()) {
  std::error_code ec;
  if (fs::exists(path_, ec) && fs::file_size(path_, ec) >= bytes) {
    held_ = true;
    return;
  }
  // Written, not fallocate'd: the room must really be there (tmpfs and
  // some file systems do not reserve blocks for a hole).
  std::ofstream f(path_, std::ios::binary | std::ios::trunc);
  const std::vector<char> block(1 << 16, 0);
  for (uint64_t written = 0; f && written < bytes; written += block.size()) f.write(block.data(), block.size());
  f.flush();
  held_ = static_cast<bool>(f);
  if (!held_) fs::remove(path_, ec);  // a disk already full: no reserve
}

bool SpaceReserve::release() {
  if (!held_) return false;
  std::error_code ec;
  fs::remove(path_, ec);
  held_ = false;
  return !ec;
}

}  // namespace ase::server
