#pragma once
// The state directory (--state-dir) as a place: who holds it, whether it can
// be written, and the space kept in reserve for the journal's last words.
//
// Owns: the lock file DIR/asered.lock (held for the server's lifetime) and
// the reserve file DIR/asered.reserve. Calls nothing of the server's.
//
// Why flock(2) on a lock file and not SQLite's locking_mode = EXCLUSIVE: the
// kernel drops an flock when its process dies (kill -9 leaves no stale
// lock), the lock is taken before the journal is opened (so two servers
// never both read or migrate it), and the file names its holder (pid and
// server id), which the refusal repeats. SQLite's exclusive mode would make
// the second server fail only at its first write, after the busy timeout,
// with "database is locked" and no holder. flock is not reliable on NFS;
// the state directory is meant to be a local folder (deploy/asered.service
// uses /var/lib/asered).

#include <cstdint>
#include <stdexcept>
#include <string>

namespace ase::server {

/// A state directory another live server holds. asered exits 2 with it.
class StateDirInUse : public std::runtime_error {
 public:
  explicit StateDirInUse(const std::string& what) : std::runtime_error(what) {}
};

/// A state directory that cannot be used as it is (not a directory, not
/// writable, read-only file system): its message names the folder and the
/// cause, and never suggests --reset-state (the journal is not the problem).
class StateDirUnusable : public std::runtime_error {
 public:
  explicit StateDirUnusable(const std::string& what) : std::runtime_error(what) {}
};

class StateDirLock {
 public:
  /// Creates DIR if needed, checks that this process can write in it, and
  /// takes the exclusive lock on DIR/asered.lock without waiting.
  /// @throws StateDirInUse naming DIR and the holder's pid and id.
  /// @throws StateDirUnusable naming DIR and the cause (errno text).
  explicit StateDirLock(const std::string& dir);
  ~StateDirLock();
  StateDirLock(const StateDirLock&) = delete;
  StateDirLock& operator=(const StateDirLock&) = delete;

  /// Records the holder's server id beside its pid (once the id is known).
  void set_holder(const std::string& server_id);
  const std::string& dir() const { return dir_; }

 private:
  std::string dir_, path_;
  int fd_ = -1;
};

/// DIR/asered.reserve: a file of `bytes` written when the server starts, so
/// that the journal can still record a job's end when the disk fills (the
/// reserve is given back and the terminal state written into its room).
class SpaceReserve {
 public:
  SpaceReserve(const std::string& dir, uint64_t bytes);
  /// Deletes the reserve file; true if there was one to give back.
  bool release();
  bool held() const { return held_; }
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  bool held_ = false;
};

}  // namespace ase::server
