#pragma once
// One writer per directory: an advisory lock file DIR/.rodpile.lock that names its owner (pid,
// host, the process's start time, since when, the command). It is taken atomically (written
// whole under a temporary name, then hard-linked into place, which fails if a lock exists) and
// removed when the DirLock goes out of scope. A lock left by a process that died (SIGKILL, power
// loss) is recognised as stale when its host is this host and its pid is gone or now belongs to
// a process that started at another time; a lock from another host is never broken silently.
#include <optional>
#include <stdexcept>
#include <string>

namespace rodpile::io {

/// The owner recorded in a lock file.
struct LockHolder {
  long pid = 0;
  std::string host;
  unsigned long long start_ticks = 0;  ///< /proc/<pid>/stat start time (0: unknown)
  std::string since;                   ///< UTC time the lock was taken
  std::string command;                 ///< what the owner is doing ("rodpile run", "rodpile sweep")
  /// "pid 1234 on host h (rodpile run, since 2026-12-21T22:40:55Z)".
  std::string describe() const;
};

/// Thrown when a directory is locked by another live writer (or by one on another host).
struct LockedError : std::runtime_error {
  LockedError(const std::string& message, LockHolder h) : std::runtime_error(message), holder(std::move(h)) {}
  LockHolder holder;
};

/// The lock file's name inside a locked directory.
inline constexpr const char* kLockFile = ".rodpile.lock";

/// The live holder of dir's lock: nullopt when there is no lock or the lock is stale (its
/// process on this host is gone). A lock from another host always counts as held.
std::optional<LockHolder> lock_holder(const std::string& dir);

class DirLock {
 public:
  /// Take dir's lock (dir must exist). `what` names the directory in messages ("run directory",
  /// "sweep directory"), `command` is recorded for other processes to read. A stale lock is
  /// replaced (note() says so). A live holder, or a holder on another host, throws LockedError
  /// naming it, unless break_lock: then its lock is removed and taken over (note() says so).
  DirLock(const std::string& dir, const std::string& what, const std::string& command,
          bool break_lock = false);
  ~DirLock();
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

  /// What happened to an earlier lock ("" when there was none).
  const std::string& note() const { return note_; }
  /// Give the lock up now (the destructor does it otherwise).
  void release();

 private:
  std::string path_, content_, note_;
  bool held_ = false;
};

}  // namespace rodpile::io
