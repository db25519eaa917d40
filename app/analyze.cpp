// `rodpile analyze`: its help and flags; the work is the library's (analysis/report.hpp): the
// observables of the paper from a run directory, a single state file or several runs, plus the
// figure scripts (scripts/plots), PNG snapshots and a movie. docs/analysis.md lists the files.
#include <omp.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "analysis/report.hpp"
#include "commands.hpp"

namespace fs = std::filesystem;
using namespace rodpile::analysis;

namespace {

const char* kAnalyzeHelp =
    "usage: rodpile analyze RUN_DIR [options]\n"
    "       rodpile analyze STATE.dump [--config CONFIG.toml] [options]\n"
    "       rodpile analyze --average RUN_DIR1 RUN_DIR2 ... --out DIR [options]\n"
    "\n"
    "Computes every observable of the paper (f = N_out/N, phi, P(cos theta), side/end contacts,\n"
    "f_n and f_t/mu, sigma_zz, strain, sliding fraction, run-out) and draws the figures.\n"
    "\n"
    "RUN_DIR      a directory written by `rodpile run`. The settled state (settle.dump) and its\n"
    "             contacts (settle.contacts.dump) are the reference; every frame of traj/ after it is\n"
    "             analysed (times are counted from the wall removal); the last one is the frame\n"
    "             'final'.\n"
    "STATE.dump   one state file: all per-frame observables. Contacts come from the matching\n"
    "             contact dump (traj/contacts.<step>.dump, X.contacts.dump) if there is one,\n"
    "             else the engine recomputes them (tangential springs zero). The force field\n"
    "             comes from --config, else a config.toml next to the file, else the defaults.\n"
    "--average    pools the settled state of several runs (e.g. different phi0 or seeds), as the\n"
    "             paper does for its profiles; needs --out.\n"
    "\n"
    "options:\n"
    "  --out DIR            output directory (default RUN_DIR/analysis, STATE.analysis/ for a file)\n"
    "  --config FILE        force field for a single state file\n"
    "  --no-plots           do not run scripts/plots/*.py\n"
    "  --no-render          no PNG snapshots\n"
    "  --no-movie           no movie of the collapse\n"
    "  --keep-going         exit 0 even if a plot script fails (the failure is still reported)\n"
    "  --strain-cutoff X    neighbour radius of the local strain [d] (default: ~30 neighbours)\n"
    "  --slip-threshold X   a contact slips when its slip over the run's output.slip_window exceeds\n"
    "                       X [d] (default 1e-3)\n"
    "  --movie-frames N     at most N movie frames (default 400; frames are strided)\n"
    "  --width PX           width of snapshots and movie frames (default 800)\n"
    "  --threads N          OpenMP threads (default: all cores or OMP_NUM_THREADS)\n"
    "  --progress MODE      auto | tty | plain | off (default auto)\n"
    "\n"
    "Outputs (docs/analysis.md): meta.json, series.csv, fout.csv, one directory per analysed frame\n"
    "(settled/, tNNNNNN/, final/), plots/fig*.png (named after the paper's figures),\n"
    "render/*.png (side and oblique views coloured by cos^2 theta) and movie/movie.mp4.\n"
    "The plot scripts run with /usr/bin/python3 (Debian's matplotlib); RODPILE_SCRIPTS overrides\n"
    "where they are looked for.\n";

using Options = AnalyzeOptions;

std::string fmt_num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

Options parse_options(const std::vector<std::string>& a) {
  Options o;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string& s = a[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= a.size()) throw std::invalid_argument("analyze: option " + s + " needs a value");
      return a[++i];
    };
    auto number = [&](double lo, double hi = 1e300) -> double {
      const std::string v = value();
      std::size_t used = 0;
      double x = 0;
      try {
        x = std::stod(v, &used);
      } catch (...) {
        used = 0;
      }
      if (used != v.size() || !std::isfinite(x) || x < lo || x > hi)
        throw std::invalid_argument(
            "analyze: " + s + " " + v + ": expected a number " +
            (hi < 1e300 ? "in [" + fmt_num(lo) + ", " + fmt_num(hi) + "]" : ">= " + fmt_num(lo)));
      return x;
    };
    if (s == "--out")
      o.out = value();
    else if (s == "--config")
      o.config = value();
    else if (s == "--progress")
      o.progress = value();
    else if (s == "--average")
      o.average = true;
    else if (s == "--no-plots")
      o.plots = false;
    else if (s == "--no-render")
      o.render = false;
    else if (s == "--no-movie")
      o.movie = false;
    else if (s == "--keep-going")
      o.keep_going = true;
    else if (s == "--strain-cutoff")
      o.strain_cutoff = number(0);
    else if (s == "--slip-threshold")
      o.slip_threshold = number(0);
    else if (s == "--movie-frames")
      o.movie_frames = static_cast<int>(number(1, 100000));
    else if (s == "--width")
      o.width = static_cast<int>(number(16, 16384));
    else if (s == "--threads")
      o.threads = static_cast<int>(number(0, 4096));  // run.threads' range
    else if (s.rfind("--", 0) == 0)
      throw std::invalid_argument("analyze: unknown option " + s + " (see rodpile analyze --help)");
    else
      o.positional.push_back(s);
  }
  if (o.progress != "auto" && o.progress != "tty" && o.progress != "plain" && o.progress != "off")
    throw std::invalid_argument("analyze: --progress " + o.progress + ": expected auto, tty, plain or off");
  return o;
}

}  // namespace

int cmd_analyze(const std::vector<std::string>& args) {
  for (const auto& a : args)
    if (a == "--help" || a == "-h") {
      std::fputs(kAnalyzeHelp, stdout);
      return 0;
    }
  const Options o = parse_options(args);
  if (o.threads > 0) omp_set_num_threads(o.threads);
  if (o.average) return analyze_average(o);
  if (o.positional.size() != 1)
    throw std::invalid_argument(
        "analyze needs exactly one RUN_DIR or STATE.dump (see rodpile analyze --help)");
  const fs::path target = o.positional[0];
  if (!fs::exists(target))
    throw std::invalid_argument("analyze: " + target.string() + ": no such file or directory");
  if (fs::is_directory(target)) return analyze_run(target, o);
  return analyze_state(target, o);
}
