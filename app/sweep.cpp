// `rodpile sweep`: parameter sweeps (local processes, Slurm / GNU parallel export) and their
// aggregation into f(mu), mu_c(l) and the compaction table. docs/sweep.md describes it all.
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "commands.hpp"
#include "sweep/aggregate.hpp"
#include "sweep/executor.hpp"
#include "sweep/sweep_spec.hpp"

namespace fs = std::filesystem;
using namespace rodpile;
using namespace rodpile::sweep;

namespace {

const char* kSweepHelp =
    "usage: rodpile sweep SWEEP.toml [options]                  run every point (continues an earlier run)\n"
    "       rodpile sweep SWEEP.toml --export slurm|parallel    write DIR/sweep.slurm or DIR/jobs.txt\n"
    "       rodpile sweep --aggregate DIR [options]             f(mu), mu_c(l), compaction tables + plots\n"
    "\n"
    "SWEEP.toml holds base = \"run.toml\" (or a [base] table), [sweep] mode = \"product\" | \"points\",\n"
    "[sweep.vary] key = [values] or {start, count | stop, step | num, scale}, [[sweep.points]] and\n"
    "[execution] jobs, threads_per_job, out, threshold, interp (see docs/sweep.md).\n"
    "\n"
    "options:\n"
    "  --jobs N          concurrent runs (default: [execution] jobs, else cores / threads)\n"
    "  --threads M       OpenMP threads per run (default: [execution] threads_per_job, else cores / jobs)\n"
    "  --out DIR         sweep directory (default: [execution] out, else runs/sweep-<name>)\n"
    "  --progress MODE   auto | tty | plain | off\n"
    "  --dry-run         validate and list the points with their state; run nothing\n"
    "  --skip-failed     do not run points again that are recorded as failed\n"
    "  --break-lock      take the sweep directory's lock from a holder that cannot be checked\n"
    "                    (another host); points locked by live runs are skipped and reported\n"
    "  --no-aggregate    do not aggregate when the sweep ends\n"
    "  --export KIND     slurm: job array DIR/sweep.slurm; parallel: DIR/jobs.txt (parallel -j N < "
    "jobs.txt)\n"
    "aggregate options:\n"
    "  --threshold F     f threshold for mu_c (default: the sweep's, else 0.3)\n"
    "  --interp MODE     auto | linear | log: interpolation variable of the crossing (auto: log mu on a\n"
    "                    geometric mu grid)\n"
    "  --no-plots        skip the PNG plots (scripts/plots/sweep_fig4.py, sweep_fig5.py)\n"
    "\n"
    "Layout: DIR/sweep.json (manifest), DIR/runs/<id>/ (one `rodpile run` directory per point, with\n"
    "config.input.toml and stderr.txt), DIR/aggregate/*.csv|md|png. SIGINT/SIGTERM stop the children\n"
    "at a checkpoint; running the same command again continues.\n";

struct SweepArgs {
  std::vector<std::string> positional;
  int jobs = -1, threads = -1;
  std::string out, progress, exp, aggregate, interp;
  double threshold = -1;
  bool dry_run = false, skip_failed = false, no_aggregate = false, no_plots = false, break_lock = false;
};

/// --jobs and --threads override execution.jobs and execution.threads_per_job: the same range
/// (without the spec's 0 = choose, which is what leaving the flag out means).
int to_int(const std::string& opt, const std::string& v) {
  const std::string key = opt == "--jobs" ? "execution.jobs" : "execution.threads_per_job";
  try {
    std::size_t pos = 0;
    const int x = std::stoi(v, &pos);
    if (pos == v.size() && x >= 1 && x <= 4096) return x;
  } catch (...) {
  }
  throw std::invalid_argument(opt + " " + v + " (" + key + "): expected an integer in 1 .. 4096");
}

SweepArgs parse(const std::vector<std::string>& a) {
  SweepArgs r;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string& s = a[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= a.size()) throw std::invalid_argument("option " + s + " needs a value");
      return a[++i];
    };
    if (s == "--jobs")
      r.jobs = to_int(s, value());
    else if (s == "--threads")
      r.threads = to_int(s, value());
    else if (s == "--out") {
      r.out = value();
      if (r.out.empty()) throw std::invalid_argument("--out '': needs a non-empty directory name");
    } else if (s == "--progress") {
      r.progress = value();
      if (r.progress != "auto" && r.progress != "tty" && r.progress != "plain" && r.progress != "off")
        throw std::invalid_argument("--progress " + r.progress + ": must be auto, tty, plain or off");
    } else if (s == "--export") {
      r.exp = value();
      if (r.exp != "slurm" && r.exp != "parallel")
        throw std::invalid_argument("--export " + r.exp + ": must be slurm or parallel");
    } else if (s == "--aggregate")
      r.aggregate = value();
    else if (s == "--threshold") {
      const std::string v = value();
      try {
        r.threshold = std::stod(v);
      } catch (...) {
        r.threshold = -1;
      }
      if (!(r.threshold > 0 && r.threshold < 1))
        throw std::invalid_argument("--threshold " + v + ": must be in (0, 1)");
    } else if (s == "--interp") {
      r.interp = value();
      (void)parse_interp(r.interp);
    } else if (s == "--dry-run")
      r.dry_run = true;
    else if (s == "--break-lock")
      r.break_lock = true;
    else if (s == "--skip-failed")
      r.skip_failed = true;
    else if (s == "--no-aggregate")
      r.no_aggregate = true;
    else if (s == "--no-plots")
      r.no_plots = true;
    else if (s.rfind("--", 0) == 0)
      throw std::invalid_argument("unknown option " + s + " (see rodpile sweep --help)");
    else
      r.positional.push_back(s);
  }
  return r;
}

std::string shell_quote(const std::string& s) {
  std::string o = "'";
  for (char c : s) o += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return o + "'";
}

/// scripts/plots next to the build tree (build/rodpile -> ../scripts/plots), or RODPILE_SCRIPTS.
std::string plots_dir() {
  std::vector<fs::path> cands;
  if (const char* e = std::getenv("RODPILE_SCRIPTS")) cands.emplace_back(e);
  const fs::path exe_dir = fs::path(self_exe()).parent_path();
  cands.push_back(exe_dir.parent_path() / "scripts" / "plots");
  cands.push_back(exe_dir / "scripts" / "plots");
  cands.push_back(fs::current_path() / "scripts" / "plots");
  for (const auto& c : cands)
    if (fs::exists(c / "sweep_fig4.py")) return c.string();
  return {};
}

void make_plots(const std::string& dir) {
  const std::string py = "/usr/bin/python3";
  const std::string sd = plots_dir();
  if (sd.empty() || access(py.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "note: no plots (need %s and scripts/plots/sweep_fig4.py; set RODPILE_SCRIPTS)\n",
                 py.c_str());
    return;
  }
  const std::string agg = (fs::path(dir) / "aggregate").string();
  for (const char* s : {"sweep_fig4", "sweep_fig5"}) {
    const std::string png = agg + "/" + s + ".png";
    const std::string cmd = py + " " + shell_quote(sd + "/" + s + ".py") + " " + shell_quote(agg) +
                            " --out " + shell_quote(png) + " >/dev/null";
    if (std::system(cmd.c_str()) == 0)
      std::printf("plot: %s\n", png.c_str());
    else
      std::fprintf(stderr, "warning: %s.py failed (the CSVs are complete)\n", s);
  }
}

int do_aggregate(const std::string& dir, double threshold, const std::string& interp, bool plots) {
  double thr = 0.3;
  Interp ip = Interp::Auto;
  const fs::path mf = fs::path(dir) / "sweep.json";
  if (fs::exists(mf)) {
    std::ifstream in(mf);
    const auto m = nlohmann::json::parse(in, nullptr, false);
    if (m.is_object()) {
      thr = m.value("threshold", thr);
      ip = parse_interp(m.value("interp", std::string("auto")));
    }
  }
  if (threshold > 0) thr = threshold;
  if (!interp.empty()) ip = parse_interp(interp);
  const AggregateResult r = aggregate_dir(dir, thr, ip);
  std::fputs(r.text.c_str(), stdout);
  if (plots) make_plots(dir);
  return 0;
}

const char* state_name(DiskState s) {
  switch (s) {
    case DiskState::Done:
      return "done";
    case DiskState::Resumable:
      return "resumable";
    default:
      return "fresh";
  }
}

}  // namespace

int cmd_sweep(const std::vector<std::string>& argv) {
  for (const auto& s : argv)
    if (s == "--help" || s == "-h") {
      std::fputs(kSweepHelp, stdout);
      return 0;
    }
  const SweepArgs a = parse(argv);
  if (!a.aggregate.empty()) {
    if (!a.positional.empty()) throw std::invalid_argument("--aggregate DIR takes no sweep file");
    return do_aggregate(a.aggregate, a.threshold, a.interp, !a.no_plots);
  }
  if (a.positional.size() != 1)
    throw std::invalid_argument("sweep needs exactly one SWEEP.toml (see --help)");
  const SweepSpec spec = parse_sweep_file(a.positional[0]);
  for (const auto& w : spec.warnings) std::fprintf(stderr, "warning: %s\n", w.c_str());

  ExecOptions opt;
  opt.out = a.out.empty() ? spec.exec.out : a.out;
  const auto [jobs, threads] = resolve_parallelism(a.jobs > 0 ? a.jobs : spec.exec.jobs,
                                                   a.threads > 0 ? a.threads : spec.exec.threads_per_job,
                                                   available_cores(), spec.points.size());
  opt.jobs = jobs;
  opt.threads = threads;
  opt.progress = a.progress.empty() ? "auto" : a.progress;
  opt.retry_failed = !a.skip_failed;
  opt.break_lock = a.break_lock;

  if (a.dry_run) {
    std::printf(
        "sweep %s: %zu points (%s), keys %s; %d jobs x %d threads; out %s\n", spec.name.c_str(),
        spec.points.size(), spec.mode.c_str(),
        [&] {
          std::string k;
          for (const auto& s : spec.keys) k += (k.empty() ? "" : ", ") + s;
          return k;
        }()
            .c_str(),
        opt.jobs, opt.threads, opt.out.c_str());
    for (const auto& p : spec.points)
      std::printf("  %-10s %-40s %s\n", state_name(disk_state((fs::path(opt.out) / "runs" / p.id).string())),
                  p.id.c_str(), describe(p.params).c_str());
    return 0;
  }
  if (!a.exp.empty()) {
    const std::string path = a.exp == "slurm" ? export_slurm(spec, opt) : export_parallel(spec, opt);
    std::printf("wrote %s (%zu points, %d threads each)\n", path.c_str(), spec.points.size(), opt.threads);
    if (a.exp == "slurm")
      std::printf("submit: sbatch %s    afterwards: rodpile sweep --aggregate %s\n", path.c_str(),
                  opt.out.c_str());
    else
      std::printf("run: parallel -j %d < %s    afterwards: rodpile sweep --aggregate %s\n", opt.jobs,
                  path.c_str(), opt.out.c_str());
    return 0;
  }
  std::fprintf(stderr, "sweep %s: %zu points, %d jobs x %d threads -> %s\n", spec.name.c_str(),
               spec.points.size(), opt.jobs, opt.threads, opt.out.c_str());
  const int rc = run_local(spec, opt);
  if (rc != 130 && !a.no_aggregate) do_aggregate(opt.out, a.threshold, a.interp, !a.no_plots);
  return rc;
}
