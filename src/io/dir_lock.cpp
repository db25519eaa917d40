#include "io/dir_lock.hpp"

#include <fcntl.h>
#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fstream>
#include <sstream>

#include "io/atomic_file.hpp"

namespace rodpile::io {
namespace {

std::string this_host() {
  char b[256] = {};
  if (::gethostname(b, sizeof b - 1) != 0) return "unknown";
  return b;
}

/// Start time of a process in clock ticks since boot (field 22 of /proc/<pid>/stat), 0 if unknown.
unsigned long long start_ticks(long pid) {
  std::ifstream in("/proc/" + std::to_string(pid) + "/stat");
  std::string s;
  if (!in || !std::getline(in, s)) return 0;
  const auto close = s.rfind(')');  // the command name may hold spaces and parentheses
  if (close == std::string::npos) return 0;
  std::istringstream fields(s.substr(close + 2));
  std::string f;
  for (int k = 3; k <= 22 && fields >> f; ++k)
    if (k == 22) return std::strtoull(f.c_str(), nullptr, 10);
  return 0;
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char b[32];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return b;
}

std::string format(const LockHolder& h) {
  return "pid " + std::to_string(h.pid) + "\nhost " + h.host + "\nstart " + std::to_string(h.start_ticks) +
         "\nsince " + h.since + "\ncommand " + h.command + "\n";
}

std::optional<std::string> read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

LockHolder parse(const std::string& text) {
  LockHolder h;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    const auto sp = line.find(' ');
    const std::string k = line.substr(0, sp), v = sp == std::string::npos ? "" : line.substr(sp + 1);
    if (k == "pid") h.pid = std::strtol(v.c_str(), nullptr, 10);
    if (k == "host") h.host = v;
    if (k == "start") h.start_ticks = std::strtoull(v.c_str(), nullptr, 10);
    if (k == "since") h.since = v;
    if (k == "command") h.command = v;
  }
  return h;
}

/// Whether the holder may still be writing: always for another host (we cannot tell), else
/// while its pid exists and, where both are known, started at the recorded time.
bool alive(const LockHolder& h) {
  if (h.host != this_host()) return true;
  if (h.pid <= 0) return false;
  if (::kill(static_cast<pid_t>(h.pid), 0) != 0 && errno == ESRCH) return false;
  const unsigned long long now = start_ticks(h.pid);
  return h.start_ticks == 0 || now == 0 || now == h.start_ticks;
}

}  // namespace

std::string LockHolder::describe() const {
  return "pid " + std::to_string(pid) + " on host " + host + " (" + (command.empty() ? "?" : command) +
         ", since " + (since.empty() ? "?" : since) + ")";
}

std::optional<LockHolder> lock_holder(const std::string& dir) {
  const auto text = read_text(dir + "/" + kLockFile);
  if (!text) return std::nullopt;
  const LockHolder h = parse(*text);
  if (!alive(h)) return std::nullopt;
  return h;
}

DirLock::DirLock(const std::string& dir, const std::string& what, const std::string& command, bool break_lock)
    : path_(dir + "/" + kLockFile) {
  LockHolder me;
  me.pid = static_cast<long>(::getpid());
  me.host = this_host();
  me.start_ticks = start_ticks(me.pid);
  me.since = utc_now();
  me.command = command;
  content_ = format(me);
  const std::string tmp = path_ + ".tmp." + std::to_string(me.pid);
  write_file_atomic(tmp, std::string_view(content_));
  struct Unlink {
    const std::string& p;
    ~Unlink() { ::unlink(p.c_str()); }
  } unlink_tmp{tmp};
  for (int attempt = 0; attempt < 20; ++attempt) {
    if (::link(tmp.c_str(), path_.c_str()) == 0) {
      held_ = true;
      return;
    }
    if (errno != EEXIST)
      throw WriteError("cannot create the lock file '" + path_ + "': " + std::strerror(errno));
    const auto text = read_text(path_);
    if (!text) continue;  // released meanwhile: try again
    const LockHolder h = parse(*text);
    const bool live = alive(h);
    if (live && !break_lock) {
      const bool other_host = h.host != me.host;
      throw LockedError(
          what + " " + dir + " is locked by " + h.describe() +
              (other_host ? ": a process on another host may still be writing it; if it is gone, "
                            "run again with --break-lock"
                          : ": one process writes a directory at a time; wait for it or stop it"),
          h);
    }
    // Move the old lock aside under a name of our own, and remove it only if it is still the
    // one we judged (another process may have replaced a stale lock in between).
    const std::string aside = path_ + ".old." + std::to_string(me.pid);
    if (std::rename(path_.c_str(), aside.c_str()) != 0) continue;
    const auto moved = read_text(aside);
    if (moved && *moved == *text) {
      note_ = std::string(live ? "broke the lock of " : "replaced the stale lock of ") + h.describe() +
              (live ? "" : ", which is no longer running");
      ::unlink(aside.c_str());
    } else {
      // Not the lock we judged: put it back (if yet another one is in place, that one stays).
      static_cast<void>(::link(aside.c_str(), path_.c_str()));
      ::unlink(aside.c_str());
    }
  }
  throw WriteError("cannot take the lock '" + path_ + "': it kept changing hands");
}

void DirLock::release() {
  if (!held_) return;
  held_ = false;
  const auto text = read_text(path_);
  if (text && *text == content_) ::unlink(path_.c_str());
}

DirLock::~DirLock() { release(); }

}  // namespace rodpile::io
