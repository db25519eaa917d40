// Sweep execution: manifest, child processes, progress view, signal forwarding, exports.
#include "sweep/executor.hpp"

#include <fcntl.h>
#include <sys/ioctl.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <deque>
#include <filesystem>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>

#include "io/atomic_file.hpp"
#include "io/dir_lock.hpp"
#include "run/run_dir.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace rodpile::sweep {

namespace {

volatile std::sig_atomic_t g_signal = 0;
extern "C" void on_sweep_signal(int sig) { g_signal = sig; }

double now_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string hms(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--:--";
  const long t = std::lround(s);
  char b[32];
  std::snprintf(b, sizeof b, "%02ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

std::string iso_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  localtime_r(&t, &tm);
  char b[64];
  std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%S%z", &tm);
  return b;
}

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return {};
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string run_dir(const std::string& out, const std::string& id) {
  return (fs::path(out) / "runs" / id).string();
}

/// The last `n` non-empty lines of a file, starting at byte `offset`.
std::vector<std::string> tail_lines(const std::string& path, std::uintmax_t offset, std::size_t n) {
  std::string text = read_text(path);
  if (offset < text.size()) text = text.substr(offset);
  std::vector<std::string> lines;
  std::istringstream in(text);
  std::string l;
  while (std::getline(in, l))
    if (!l.empty() && l.rfind("=== rodpile sweep", 0) != 0) lines.push_back(l);
  if (lines.size() > n) lines.erase(lines.begin(), lines.end() - static_cast<std::ptrdiff_t>(n));
  return lines;
}

/// Single-quote for sh.
std::string shq(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

/// Terminal/plain progress of the whole sweep.
class SweepProgress {
 public:
  SweepProgress(const std::string& mode, std::string name) : name_(std::move(name)) {
    const bool tty = isatty(fileno(stderr)) != 0;
    mode_ = mode == "auto" || mode.empty() ? (tty ? "tty" : "plain") : mode;
  }
  /// An event line (start / done / failed); keeps the TTY status line below it.
  void event(const std::string& line, const std::string& status) {
    if (mode_ == "off") return;
    if (mode_ == "tty") {
      std::fprintf(stderr, "\r\033[K%s\n", line.c_str());
      status_line(status, true);
    } else {
      std::fprintf(stderr, "[sweep %s] %s  [%s]\n", name_.c_str(), line.c_str(), status.c_str());
      last_plain_ = now_s();
    }
    std::fflush(stderr);
  }
  void tick(const std::string& status) {
    if (mode_ == "tty") {
      status_line(status, false);
    } else if (mode_ == "plain" && now_s() - last_plain_ > 60) {
      std::fprintf(stderr, "[sweep %s] %s\n", name_.c_str(), status.c_str());
      last_plain_ = now_s();
    }
  }
  void finish() {
    if (mode_ == "tty" && drawn_) std::fprintf(stderr, "\n");
    drawn_ = false;
  }

 private:
  void status_line(const std::string& status, bool force) {
    const double t = now_s();
    if (!force && t - last_tty_ < 0.5) return;
    last_tty_ = t;
    std::size_t width = 120;
    winsize ws{};
    if (ioctl(fileno(stderr), TIOCGWINSZ, &ws) == 0 && ws.ws_col > 10) width = ws.ws_col - 1;
    std::string s = "[sweep " + name_ + "] " + status;
    if (s.size() > width) s = s.substr(0, width);
    std::fprintf(stderr, "\r\033[K%s", s.c_str());
    std::fflush(stderr);
    drawn_ = true;
  }
  std::string name_, mode_;
  double last_tty_ = 0, last_plain_ = now_s();
  bool drawn_ = false;
};

json manifest_json(const SweepSpec& spec, const ExecOptions& opt, const std::vector<PointState>& st) {
  json m;
  m["format"] = "rodpile-sweep/1";
  m["name"] = spec.name;
  m["sweep_file"] =
      spec.source == "<string>" ? spec.source : fs::absolute(spec.source).lexically_normal().string();
  m["base"] = spec.base_source;
  m["mode"] = spec.mode;
  m["keys"] = spec.keys;
  m["threshold"] = spec.exec.threshold;
  m["interp"] = interp_name(spec.exec.interp);
  m["execution"] = {{"jobs", opt.jobs}, {"threads_per_job", opt.threads}};
  m["updated"] = iso_now();
  std::map<std::string, int> counts{
      {"done", 0}, {"running", 0}, {"failed", 0}, {"pending", 0}, {"interrupted", 0}};
  json pts = json::array();
  for (std::size_t i = 0; i < spec.points.size(); ++i) {
    const Point& p = spec.points[i];
    const PointState& s = st[i];
    ++counts[s.status];
    json params = json::object();
    for (const auto& [k, v] : p.params) params[k] = v.json;
    json j{{"id", p.id},         {"dir", "runs/" + p.id},  {"params", params},
           {"status", s.status}, {"attempts", s.attempts}, {"wall_s", s.wall_s}};
    if (!s.last_action.empty()) j["last_action"] = s.last_action;
    if (s.status == "failed") {
      j["exit_code"] = s.exit_code;
      j["stderr_tail"] = s.stderr_tail;
    }
    pts.push_back(j);
  }
  m["counts"] = counts;
  m["points"] = pts;
  return m;
}

}  // namespace

DiskState disk_state(const std::string& dir) {
  // The run layer says whether it is done (a damaged summary counts as unfinished); any other
  // point with a checkpoint, a failed or a locked one too, is resumed.
  if (rundir::status(dir) == rundir::Status::Done) return DiskState::Done;
  if (fs::exists(fs::path(dir) / rundir::kCheckpoint)) return DiskState::Resumable;
  return DiskState::Fresh;
}

std::string self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  return ec ? std::string("rodpile") : p.string();
}

std::vector<PointState> prepare_sweep_dir(const SweepSpec& spec, const ExecOptions& opt) {
  std::vector<std::string> conflicts;
  for (const Point& p : spec.points) {
    const fs::path f = fs::path(run_dir(opt.out, p.id)) / "config.input.toml";
    if (fs::exists(f) && read_text(f) != p.config_toml) conflicts.push_back(p.id);
  }
  if (!conflicts.empty()) {
    std::vector<std::string> e;
    e.push_back(std::to_string(conflicts.size()) + " point(s) of " + opt.out +
                " were made with a different configuration (the base or the sweep file changed), e.g. " +
                conflicts.front() +
                "; choose another execution.out / --out, or delete those point directories");
    throw ConfigError(spec.source, e);
  }
  fs::create_directories(fs::path(opt.out) / "runs");
  std::map<std::string, json> old;
  const fs::path mf = fs::path(opt.out) / "sweep.json";
  if (fs::exists(mf)) {
    try {
      std::ifstream in(mf);
      const json m = json::parse(in);
      for (const auto& p : m.at("points")) old[p.at("id").get<std::string>()] = p;
    } catch (const std::exception&) {
      // an unreadable manifest is rebuilt from the run directories
    }
  }
  std::vector<PointState> st(spec.points.size());
  for (std::size_t i = 0; i < spec.points.size(); ++i) {
    const Point& p = spec.points[i];
    const std::string d = run_dir(opt.out, p.id);
    fs::create_directories(d);
    const fs::path f = fs::path(d) / "config.input.toml";
    if (!fs::exists(f)) io::write_file_atomic(f.string(), std::string_view(p.config_toml));
    PointState& s = st[i];
    if (auto it = old.find(p.id); it != old.end()) {
      const json& o = it->second;
      s.attempts = o.value("attempts", 0);
      s.wall_s = o.value("wall_s", 0.0);
      s.last_action = o.value("last_action", "");
      if (o.value("status", "") == "failed") {
        s.status = "failed";
        s.exit_code = o.value("exit_code", 0);
        s.stderr_tail = o.value("stderr_tail", std::vector<std::string>{});
      }
    }
    if (disk_state(d) == DiskState::Done)
      s.status = "done";
    else if (s.status != "failed")
      s.status = "pending";
  }
  write_manifest(spec, opt, st);
  return st;
}

void write_manifest(const SweepSpec& spec, const ExecOptions& opt, const std::vector<PointState>& st) {
  const std::string text = manifest_json(spec, opt, st).dump(2) + "\n";
  io::write_file_atomic((fs::path(opt.out) / "sweep.json").string(), std::string_view(text));
}

int run_local(const SweepSpec& spec, const ExecOptions& opt) {
  fs::create_directories(opt.out);
  const io::DirLock lock(opt.out, "sweep directory", "rodpile sweep", opt.break_lock);
  if (!lock.note().empty()) std::fprintf(stderr, "note: %s\n", lock.note().c_str());
  std::vector<PointState> st = prepare_sweep_dir(spec, opt);
  const std::string exe = opt.exe.empty() ? self_exe() : opt.exe;
  const int jobs = std::max(1, opt.jobs);
  const std::string threads = std::to_string(std::max(1, opt.threads));
  setenv("OMP_NUM_THREADS", threads.c_str(), 1);

  std::deque<std::size_t> queue;
  std::vector<double> walls, resumed_walls;
  for (std::size_t i = 0; i < st.size(); ++i) {
    if (st[i].status == "done") {
      if (st[i].last_action == "run" && st[i].wall_s > 0) walls.push_back(st[i].wall_s);
    } else if (st[i].status != "failed" || opt.retry_failed) {
      queue.push_back(i);
    }
  }

  struct Child {
    pid_t pid;
    std::size_t idx;
    double t0;
    std::uintmax_t err_offset;
  };
  std::vector<Child> running;

  struct sigaction sa {};
  sa.sa_handler = on_sweep_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {
  }, old_term{}, old_hup{};
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);
  sigaction(SIGHUP, &sa, &old_hup);
  g_signal = 0;

  SweepProgress progress(opt.progress, spec.name);
  const double t_start = now_s();
  int n_failed_now = 0, n_interrupted = 0, n_locked = 0;
  bool stopping = false;

  auto counts = [&]() {
    int done = 0, failed = 0;
    for (const auto& s : st) {
      done += s.status == "done";
      failed += s.status == "failed";
    }
    const double mean =
        !walls.empty() ? std::accumulate(walls.begin(), walls.end(), 0.0) / walls.size()
        : !resumed_walls.empty()
            ? std::accumulate(resumed_walls.begin(), resumed_walls.end(), 0.0) / resumed_walls.size()
            : -1.0;
    double eta = -1;
    if (mean > 0) {
      double rem = static_cast<double>(queue.size()) * mean;
      for (const auto& c : running) rem += std::max(0.0, mean - (now_s() - c.t0));
      eta = rem / jobs;
    }
    char b[256];
    std::snprintf(b, sizeof b, "%d/%zu done, %zu running, %d failed, %zu pending | elapsed %s | ETA %s", done,
                  st.size(), running.size(), failed, queue.size(), hms(now_s() - t_start).c_str(),
                  queue.empty() && running.empty() ? "00:00:00" : hms(eta).c_str());
    std::string s = b;
    if (!running.empty()) {
      s += " | running:";
      for (const auto& c : running) s += " " + spec.points[c.idx].id + " (" + hms(now_s() - c.t0) + ")";
    }
    return s;
  };

  auto spawn = [&](std::size_t idx) {
    const Point& p = spec.points[idx];
    const std::string d = run_dir(opt.out, p.id);
    const bool resume = disk_state(d) == DiskState::Resumable;
    PointState& s = st[idx];
    ++s.attempts;
    s.last_action = resume ? "resume" : "run";
    const std::string err_path = d + "/stderr.txt";
    std::error_code ec;
    const std::uintmax_t off = fs::exists(err_path) ? fs::file_size(err_path, ec) : 0;
    io::append_file(err_path, "=== rodpile sweep: attempt " + std::to_string(s.attempts) + " (" +
                                  s.last_action + ") at " + iso_now() + " ===\n");
    std::vector<std::string> args{exe, "run"};
    if (resume)
      args.insert(args.end(), {"--resume", d});
    else
      args.insert(args.end(), {d + "/config.input.toml", "--out", d, "--overwrite"});  // the sweep owns d
    args.insert(args.end(), {"--threads", threads, "--progress", "off"});
    std::vector<char*> argv;
    for (auto& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    const std::string out_path = d + "/stdout.txt";
    const pid_t parent = getpid();
    std::fflush(nullptr);
    const pid_t pid = fork();
    if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
    if (pid == 0) {
      // Child: die with the sweep (SIGTERM makes rodpile run checkpoint), own stdout/stderr files.
      prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (getppid() != parent) _exit(130);
      signal(SIGINT, SIG_DFL);
      signal(SIGTERM, SIG_DFL);
      signal(SIGHUP, SIG_DFL);
      const int fo = open(out_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      const int fe = open(err_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      if (fo >= 0) dup2(fo, 1);
      if (fe >= 0) dup2(fe, 2);
      execv(exe.c_str(), argv.data());
      const char* m = "rodpile sweep: exec failed\n";
      (void)!write(2, m, std::strlen(m));
      _exit(127);
    }
    s.status = "running";
    running.push_back({pid, idx, now_s(), off});
    write_manifest(spec, opt, st);
    progress.event("start  " + p.id + (resume ? " (resume)" : ""), counts());
  };

  auto reap = [&](const Child& c, int wstatus) {
    const Point& p = spec.points[c.idx];
    PointState& s = st[c.idx];
    const std::string d = run_dir(opt.out, p.id);
    const int code = WIFEXITED(wstatus) ? WEXITSTATUS(wstatus) : 128 + WTERMSIG(wstatus);
    s.wall_s = now_s() - c.t0;
    const DiskState ds = disk_state(d);
    std::string line;
    if (code == 0 && ds == DiskState::Done) {
      s.status = "done";
      s.exit_code = 0;
      s.stderr_tail.clear();
      (s.last_action == "run" ? walls : resumed_walls).push_back(s.wall_s);
      line = "done   " + p.id + " (" + hms(s.wall_s) + ")";
    } else if ((stopping || code == 130 || code == 128 + SIGTERM || code == 128 + SIGINT) &&
               ds != DiskState::Done) {
      s.status = "interrupted";
      ++n_interrupted;
      line =
          "stopped " + p.id + (ds == DiskState::Resumable ? " (checkpoint written)" : " (no checkpoint yet)");
    } else {
      s.status = "failed";
      s.exit_code = code;
      s.stderr_tail = tail_lines(d + "/stderr.txt", c.err_offset, 20);
      if (code == 0)
        s.stderr_tail.push_back("exit status 0 but summary.json does not say \"status\": \"done\"");
      ++n_failed_now;
      line = "FAILED " + p.id + " (exit " + std::to_string(code) + ")" +
             (s.stderr_tail.empty() ? std::string() : ": " + s.stderr_tail.back()) + "  -> " + d +
             "/stderr.txt";
    }
    write_manifest(spec, opt, st);
    progress.event(line, counts());
  };

  while (!queue.empty() || !running.empty()) {
    if (g_signal && !stopping) {
      stopping = true;
      progress.event("signal " + std::to_string(static_cast<int>(g_signal)) + ": asking " +
                         std::to_string(running.size()) + " run(s) to checkpoint and stop",
                     counts());
      for (const auto& c : running) kill(c.pid, SIGTERM);
      queue.clear();
    }
    while (!stopping && static_cast<int>(running.size()) < jobs && !queue.empty()) {
      const std::size_t idx = queue.front();
      queue.pop_front();
      // A point that another process writes (a Slurm task, a manual run) is left to it.
      if (const auto h = io::lock_holder(run_dir(opt.out, spec.points[idx].id))) {
        ++n_locked;
        progress.event("skip   " + spec.points[idx].id + ": locked by " + h->describe(), counts());
        continue;
      }
      spawn(idx);
    }
    for (std::size_t k = 0; k < running.size();) {
      int ws = 0;
      const pid_t r = waitpid(running[k].pid, &ws, WNOHANG);
      if (r == running[k].pid) {
        const Child c = running[k];
        running.erase(running.begin() + static_cast<std::ptrdiff_t>(k));
        reap(c, ws);
      } else {
        ++k;
      }
    }
    progress.tick(counts());
    if (!queue.empty() || !running.empty()) usleep(100000);
  }
  // Points never started because of the stop stay pending.
  for (auto& s : st)
    if (s.status == "running") s.status = "pending";
  write_manifest(spec, opt, st);
  progress.finish();
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  sigaction(SIGHUP, &old_hup, nullptr);

  int done = 0, failed = 0;
  for (const auto& s : st) {
    done += s.status == "done";
    failed += s.status == "failed";
  }
  std::fprintf(
      stderr, "sweep %s: %d/%zu done, %d failed, %zu not finished%s%s (%s)\n", spec.name.c_str(), done,
      st.size(), failed, st.size() - done - failed,
      n_locked > 0 ? (", " + std::to_string(n_locked) + " skipped as locked by other processes").c_str() : "",
      stopping ? "; interrupted, run the same command again to continue" : "",
      (fs::path(opt.out) / "sweep.json").string().c_str());
  if (stopping) return 130;
  if (n_locked > 0 && failed == 0) return 75;  // EX_TEMPFAIL: run it again when the others are done
  return failed > 0 ? 1 : 0;
}

std::string slurm_script(const SweepSpec& spec, const std::string& dir, const std::string& exe, int threads) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
    << "# rodpile sweep '" << spec.name << "': a Slurm job array with one task per point ("
    << spec.points.size() << " points).\n"
    << "# Written by `rodpile sweep " << spec.source << " --export slurm`. Submit with\n"
    << "#   sbatch " << dir << "/sweep.slurm        (add --time, --partition, ... on the command line)\n"
    << "# A task skips a point whose summary.json says \"status\": \"done\", resumes a point that has a\n"
    << "# checkpoint.bin, and starts the others; resubmitting the script continues an unfinished sweep.\n"
    << "# Afterwards: rodpile sweep --aggregate " << dir << "\n"
    << "#SBATCH --job-name=rodpile-" << spec.name << "\n"
    << "#SBATCH --array=0-" << (spec.points.empty() ? 0 : spec.points.size() - 1) << "\n"
    << "#SBATCH --ntasks=1\n"
    << "#SBATCH --cpus-per-task=" << threads << "\n"
    << "#SBATCH --output=" << dir << "/slurm-logs/%A_%a.out\n"
    << "set -u\n"
    << "RODPILE=\"${RODPILE:-" << exe << "}\"\n"
    << "SWEEP_DIR=\"${SWEEP_DIR:-" << dir << "}\"\n"
    << "THREADS=\"${SLURM_CPUS_PER_TASK:-" << threads << "}\"\n"
    << "ids=(\n";
  for (const auto& p : spec.points) s << "  " << p.id << "\n";
  s << ")\n"
    << "id=\"${ids[$SLURM_ARRAY_TASK_ID]}\"\n"
    << "d=\"$SWEEP_DIR/runs/$id\"\n"
    << "if \"$RODPILE\" status --is done \"$d\"; then echo \"$id: already done\"; exit 0; fi\n"
    << "echo \"=== rodpile sweep: slurm task ${SLURM_ARRAY_JOB_ID:-?}_${SLURM_ARRAY_TASK_ID} on $(hostname) "
       "at "
       "$(date -Iseconds) ===\" >> \"$d/stderr.txt\"\n"
    << "if [ -f \"$d/checkpoint.bin\" ]; then\n"
    << "  exec \"$RODPILE\" run --resume \"$d\" --threads \"$THREADS\" --progress plain "
       "2>>\"$d/stderr.txt\"\n"
    << "else\n"
    << "  exec \"$RODPILE\" run \"$d/config.input.toml\" --out \"$d\" --overwrite --threads \"$THREADS\" "
       "--progress plain "
       "2>>\"$d/stderr.txt\"\n"
    << "fi\n";
  return s.str();
}

std::string parallel_jobs(const SweepSpec& spec, const std::string& dir, const std::string& exe,
                          int threads) {
  std::ostringstream s;
  const std::string r = "\"${RODPILE:-" + exe + "}\"";
  const std::string t = std::to_string(threads);
  for (const auto& p : spec.points) {
    const std::string d = shq(dir + "/runs/" + p.id);
    s << "d=" << d << "; " << r << " status --is done \"$d\" || { if [ -f \"$d/checkpoint.bin\" ]; "
      << "then " << r << " run --resume \"$d\" --threads " << t << " --progress off; else " << r
      << " run \"$d/config.input.toml\" --out \"$d\" --overwrite --threads " << t
      << " --progress off; fi; } 2>>\"$d/stderr.txt\"\n";
  }
  return s.str();
}

std::string export_slurm(const SweepSpec& spec, const ExecOptions& opt) {
  prepare_sweep_dir(spec, opt);
  const std::string dir = fs::absolute(opt.out).lexically_normal().string();
  fs::create_directories(fs::path(dir) / "slurm-logs");
  const std::string path = dir + "/sweep.slurm";
  io::write_file_atomic(path, std::string_view(slurm_script(spec, dir, opt.exe.empty() ? self_exe() : opt.exe,
                                                            std::max(1, opt.threads))));
  fs::permissions(path, fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  return path;
}

std::string export_parallel(const SweepSpec& spec, const ExecOptions& opt) {
  prepare_sweep_dir(spec, opt);
  const std::string dir = fs::absolute(opt.out).lexically_normal().string();
  const std::string path = dir + "/jobs.txt";
  io::write_file_atomic(
      path, std::string_view(
                parallel_jobs(spec, dir, opt.exe.empty() ? self_exe() : opt.exe, std::max(1, opt.threads))));
  return path;
}

}  // namespace rodpile::sweep
