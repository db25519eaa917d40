// rodpile command-line interface: run, check (analyze and sweep are added by their modules).
#include <cstdio>
#include <cstring>
#include <exception>
#include <iostream>
#include <string>
#include <vector>

#include "commands.hpp"
#include "config/config.hpp"
#include "core/version.hpp"
#include "engine/simulation.hpp"
#include "io/atomic_file.hpp"
#include "io/dir_lock.hpp"
#include "protocol/runner.hpp"
#include "run/run_dir.hpp"

using namespace rodpile;

namespace {

const char* kMainHelp =
    "rodpile - DEM of frictional spherocylinder rods (column collapse of granular rods)\n"
    "\n"
    "usage: rodpile <command> [options]\n"
    "\n"
    "commands:\n"
    "  run [CONFIG.toml] [--out DIR] [--threads N] [--set key=value]...   run a job (no config: the default "
    "job)\n"
    "  run --resume DIR [--threads N]                                      continue a run from its "
    "checkpoint\n"
    "  check CONFIG.toml [--set key=value]...                              validate and print the resolved "
    "config\n"
    "  analyze RUN_DIR | STATE.dump | --average RUN_DIR... --out DIR      observables, figures, snapshots, "
    "movie\n"
    "  sweep SWEEP.toml [--export slurm|parallel] | --aggregate DIR         parameter sweeps, mu_c(l)\n"
    "  status RUN_DIR... | --is STATUS RUN_DIR                             what a run directory holds\n"
    "\n"
    "options:\n"
    "  --help       help for rodpile or a command (rodpile run --help)\n"
    "  --version    version and git hash\n"
    "\n"
    "docs: README.md, docs/config.md (every key), docs/model.md (the physics)\n";

const char* kRunHelp =
    "usage: rodpile run [CONFIG.toml] [options]\n"
    "       rodpile run --resume DIR [options]\n"
    "       rodpile run --branch CHECKPOINT --out DIR [--set key=value]... [--zero-velocities]\n"
    "\n"
    "Runs the stages of CONFIG.toml (default: prepare, settle, collapse). Without CONFIG.toml the\n"
    "built-in default job runs: a reduced column collapse that takes a few minutes on 2 cores.\n"
    "\n"
    "options:\n"
    "  --out DIR          run directory (default runs/<run.name>)\n"
    "  --threads N        OpenMP threads (default run.threads, 0 = all cores)\n"
    "  --set key=value    override a config key, e.g. --set contact.mu=0.05 (repeatable)\n"
    "  --resume DIR       continue the run in DIR from its checkpoint (bitwise identical)\n"
    "  --progress MODE    auto | tty | plain | off\n"
    "  --overwrite        start afresh in a DIR that holds a run: its files (checkpoint, logs, traj/,\n"
    "                     analysis/, stage dumps) are removed first\n"
    "  --break-lock       take DIR's lock from a holder that cannot be checked (another host)\n"
    "  --branch CKPT      a new run in --out DIR from the checkpoint CKPT (a checkpoint file or a run\n"
    "                     directory) with its config changed by --set: the stage in progress goes on\n"
    "                     at its stage time, with the checkpoint's springs and forces (unchanged, it\n"
    "                     continues bitwise as the parent run would)\n"
    "  --zero-velocities  with --branch: every velocity and angular momentum set to zero first\n"
    "\n"
    "The run directory holds config.toml (resolved), log.txt, thermo.csv, traj/ (frames for OVITO),\n"
    "checkpoint.bin, <stage>.dump, final.dump and summary.json. SIGINT/SIGTERM write a checkpoint.\n"
    "One process writes a run directory at a time (lock file DIR/.rodpile.lock).\n"
    "\n"
    "exit status: 0 done (or already finished), 1 error, 2 bad input or config, 3 blow-up,\n"
    "4 DIR locked by another process, 5 an output could not be written, 130 interrupted\n";

const char* kCheckHelp =
    "usage: rodpile check CONFIG.toml [--set key=value]...\n"
    "\n"
    "Validates CONFIG.toml (unknown keys, types, ranges, the box) and prints the resolved config with\n"
    "every default filled in. Exit status 0 when valid, 2 otherwise.\n";

bool has_flag(const std::vector<std::string>& a, const char* f) {
  for (const auto& s : a)
    if (s == f) return true;
  return false;
}

struct Args {
  std::vector<std::string> positional;
  std::vector<std::string> sets;
  std::string out, resume, progress, branch;
  int threads = -1;
  bool overwrite = false, zero_velocities = false, break_lock = false;
  bool has_out = false, has_resume = false, has_branch = false;
};

/// A flag that overrides a config key goes through that key's own validation, with its message.
RunConfig via_key(const std::string& flag, const std::string& key, const std::string& toml_value) {
  return parse_config_string("", flag, {key + " = " + toml_value});
}
int cli_threads(const std::string& v) { return via_key("--threads " + v, "run.threads", v).run.threads; }
std::string cli_progress(const std::string& v) {
  return via_key("--progress " + v, "output.progress", "\"" + v + "\"").output.progress;
}

Args parse_args(const std::vector<std::string>& a) {
  Args r;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string& s = a[i];
    auto value = [&](const char* name) -> std::string {
      if (i + 1 >= a.size()) throw std::invalid_argument(std::string("option ") + name + " needs a value");
      return a[++i];
    };
    if (s == "--out") {
      r.out = value("--out");
      r.has_out = true;
    } else if (s == "--resume") {
      r.resume = value("--resume");
      r.has_resume = true;
    } else if (s == "--branch") {
      r.branch = value("--branch");
      r.has_branch = true;
    } else if (s == "--break-lock")
      r.break_lock = true;
    else if (s == "--zero-velocities")
      r.zero_velocities = true;
    else if (s == "--progress")
      r.progress = value("--progress");
    else if (s == "--set")
      r.sets.push_back(value("--set"));
    else if (s == "--overwrite")
      r.overwrite = true;
    else if (s == "--threads") {
      r.threads = cli_threads(value("--threads"));
    } else if (s.rfind("--", 0) == 0)
      throw std::invalid_argument("unknown option " + s + " (see --help)");
    else
      r.positional.push_back(s);
  }
  for (const auto& [given, v, name] :
       {std::tuple{r.has_out, r.out, "--out"}, std::tuple{r.has_resume, r.resume, "--resume"},
        std::tuple{r.has_branch, r.branch, "--branch"}})
    if (given && v.empty()) throw std::invalid_argument(std::string(name) + " '': needs a non-empty path");
  if (!r.progress.empty()) r.progress = cli_progress(r.progress);
  return r;
}

/// "--set contact.mu=0.05" -> TOML override "contact.mu = 0.05" (strings must be quoted by the user).
std::vector<std::string> overrides(const Args& a) {
  std::vector<std::string> o;
  for (const auto& s : a.sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos) throw std::invalid_argument("--set " + s + ": expected key=value");
    o.push_back(s.substr(0, eq) + " = " + s.substr(eq + 1));
  }
  return o;
}

int cmd_check(const std::vector<std::string>& argv) {
  if (has_flag(argv, "--help") || has_flag(argv, "-h")) {
    std::fputs(kCheckHelp, stdout);
    return 0;
  }
  const Args a = parse_args(argv);
  if (a.positional.size() != 1)
    throw std::invalid_argument("check needs exactly one CONFIG.toml (see --help)");
  const RunConfig cfg = parse_config_file(a.positional[0], overrides(a));
  for (const auto& w : config_warnings(cfg)) std::fprintf(stderr, "warning: %s\n", w.c_str());
  std::fputs(to_toml(cfg).c_str(), stdout);
  return 0;
}

int cmd_run(const std::vector<std::string>& argv) {
  if (has_flag(argv, "--help") || has_flag(argv, "-h")) {
    std::fputs(kRunHelp, stdout);
    return 0;
  }
  const Args a = parse_args(argv);
  RunOptions opt;
  opt.threads = a.threads;
  opt.progress = a.progress;
  opt.overwrite = a.overwrite;
  opt.break_lock = a.break_lock;
  if (a.zero_velocities && a.branch.empty())
    throw std::invalid_argument("--zero-velocities needs --branch (it edits the checkpoint's state)");
  if (!a.branch.empty()) {
    if (!a.positional.empty() || !a.resume.empty())
      throw std::invalid_argument(
          "--branch takes a checkpoint (file or run directory), not a config file or --resume");
    if (a.out.empty()) throw std::invalid_argument("--branch needs --out DIR (the new run directory)");
    opt.out_dir = a.out;
    branch_job(a.branch, overrides(a), opt, a.zero_velocities);
    std::printf("run finished: %s/summary.json\n", opt.out_dir.c_str());
    return 0;
  }
  if (!a.resume.empty()) {
    if (!a.positional.empty())
      throw std::invalid_argument("--resume takes the run directory, not a config file");
    try {
      resume_job(a.resume, opt);
    } catch (const AlreadyFinished& e) {
      std::printf("%s\n", e.what());
      return 0;
    }
    std::printf("run finished: %s/summary.json\n", a.resume.c_str());
    return 0;
  }
  if (a.positional.size() > 1) throw std::invalid_argument("run takes at most one CONFIG.toml (see --help)");
  RunConfig cfg;
  if (a.positional.empty()) {
    cfg = default_job();
    if (!a.sets.empty()) cfg = parse_config_string(to_toml(cfg), "<default job>", overrides(a));
  } else {
    cfg = parse_config_file(a.positional[0], overrides(a));
  }
  for (const auto& w : config_warnings(cfg)) std::fprintf(stderr, "warning: %s\n", w.c_str());
  opt.out_dir = a.out.empty() ? "runs/" + cfg.run.name : a.out;
  run_job(cfg, opt);
  std::printf("run finished: %s/summary.json\n", opt.out_dir.c_str());
  return 0;
}

const char* kStatusHelp =
    "usage: rodpile status RUN_DIR...\n"
    "       rodpile status --is STATUS RUN_DIR\n"
    "\n"
    "Says what each run directory holds, from its files alone (one line each: DIR: STATUS, details):\n"
    "  missing    no such directory\n"
    "  empty      no run in it (no summary.json, no checkpoint)\n"
    "  running    a live process holds its lock\n"
    "  failed     summary.json says the run failed: a blow-up, or a failed write (which\n"
    "             rodpile run --resume DIR redoes once the disk has room)\n"
    "  resumable  unfinished with a checkpoint: rodpile run --resume DIR continues it\n"
    "  stopped    unfinished without a checkpoint: it must start again\n"
    "  done       finished\n"
    "With --is, prints nothing and exits 0 when DIR's status is STATUS, 1 when not (for scripts:\n"
    "the exported Slurm and GNU parallel sweeps skip a point with `rodpile status --is done DIR`).\n";

int cmd_status(const std::vector<std::string>& a) {
  if (a.empty() || a[0] == "--help" || a[0] == "-h") {
    std::fputs(kStatusHelp, a.empty() ? stderr : stdout);
    return a.empty() ? 2 : 0;
  }
  if (a[0] == "--is") {
    if (a.size() != 3)
      throw std::invalid_argument(
          "status --is takes one status and one run directory (see rodpile status --help)");
    bool known = false;
    std::string names;
    for (const rundir::Status s : rundir::kStatuses) {
      known = known || a[1] == rundir::status_name(s);
      names += (names.empty() ? "" : ", ") + std::string(rundir::status_name(s));
    }
    if (!known) throw std::invalid_argument("status --is " + a[1] + ": unknown status (" + names + ")");
    return a[1] == rundir::status_name(rundir::status(a[2])) ? 0 : 1;
  }
  for (const std::string& d : a) {
    if (!d.empty() && d[0] == '-') throw std::invalid_argument("status: unknown option '" + d + "'");
    const rundir::Status st = rundir::status(d);
    std::string detail;
    if (st == rundir::Status::Running) {
      if (const auto h = io::lock_holder(d)) detail = h->describe();
    } else if (st != rundir::Status::Missing && st != rundir::Status::Empty) {
      try {
        const nlohmann::json s = rundir::read_summary(d);
        std::string done;
        for (const auto& x : s.value("stages", nlohmann::json::array()))
          if (x.value("status", "") == "done") done += (done.empty() ? "" : ", ") + x.value("name", "?");
        detail = "stages done: " + (done.empty() ? std::string("none") : done);
        if (s.contains("error") && s["error"].is_string())
          detail += "; error: " + s["error"].get<std::string>();
      } catch (const std::exception& e) {
        detail = e.what();
      }
    }
    std::printf("%s: %s%s%s\n", d.c_str(), rundir::status_name(st), detail.empty() ? "" : ", ",
                detail.c_str());
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  try {
    if (args.empty() || args[0] == "--help" || args[0] == "-h" || args[0] == "help") {
      std::fputs(kMainHelp, stdout);
      return args.empty() ? 1 : 0;
    }
    if (args[0] == "--version") {
      std::printf("rodpile %s (git %s)\n", kVersion, kGitHash);
      return 0;
    }
    const std::string cmd = args[0];
    const std::vector<std::string> rest(args.begin() + 1, args.end());
    if (cmd == "run") return cmd_run(rest);
    if (cmd == "check") return cmd_check(rest);
    if (cmd == "analyze") return cmd_analyze(rest);
    if (cmd == "sweep") return cmd_sweep(rest);
    if (cmd == "status") return cmd_status(rest);
    std::fprintf(stderr, "rodpile: unknown command '%s' (see rodpile --help)\n", cmd.c_str());
    return 2;
  } catch (const ConfigError& e) {
    std::fprintf(stderr, "rodpile: configuration error\n%s\n", e.what());
    return 2;
  } catch (const InputError& e) {
    std::fprintf(stderr, "rodpile: invalid input: %s\n", e.what());
    return 2;
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "rodpile: %s\n", e.what());
    return 2;
  } catch (const Interrupted& e) {
    std::fprintf(stderr, "\nrodpile: %s\n", e.what());
    return 130;
  } catch (const BlowUpError& e) {
    std::fprintf(stderr, "\nrodpile: %s\n", e.what());
    return 3;
  } catch (const io::LockedError& e) {
    std::fprintf(stderr, "rodpile: %s\n", e.what());
    return 4;
  } catch (const io::WriteError& e) {
    std::fprintf(stderr, "\nrodpile: %s\n", e.what());
    return 5;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "\nrodpile: error: %s\n", e.what());
    return 1;
  }
}
