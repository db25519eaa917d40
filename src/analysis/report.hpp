#pragma once
// The analysis of a run directory, a state file or several runs, as `rodpile analyze` does it:
// every observable of the paper per frame, f(t), the figure scripts (scripts/plots), PNG
// snapshots and a movie. The CLI parses its flags into AnalyzeOptions and calls these; the
// files written are listed in docs/analysis.md.
#include <filesystem>
#include <string>
#include <vector>

namespace rodpile::analysis {

struct AnalyzeOptions {
  std::vector<std::string> positional;  ///< run directories (analyze_average)
  std::string out;                      ///< output directory ("" : RUN_DIR/analysis, STATE.analysis/)
  std::string config;             ///< force field for a single state file ("" : beside it, else defaults)
  std::string progress = "auto";  ///< auto | tty | plain | off
  bool average = false;           ///< the CLI's --average (pool the runs of `positional`)
  bool plots = true, render = true, movie = true;
  bool keep_going = false;       ///< exit status 0 even if a plot script fails
  double strain_cutoff = 0;      ///< neighbour radius of the local strain [d]; 0: about 30 neighbours
  double slip_threshold = 1e-3;  ///< a contact slips when its slip over the window exceeds this [d]
  int movie_frames = 400;        ///< at most this many movie frames
  int width = 800;               ///< snapshot and movie width [px]
  int threads = -1;              ///< OpenMP threads (-1: as set)
};

/// A run directory: the settled state and every later frame, with plots, snapshots and a movie.
/// Returns the exit status (nonzero when a plot script failed, unless keep_going).
int analyze_run(const std::filesystem::path& dir, const AnalyzeOptions& o);
/// One state file (contacts from its contact dump, else recomputed by the engine).
int analyze_state(const std::filesystem::path& file, const AnalyzeOptions& o);
/// The settled states of the runs in o.positional, pooled; needs o.out.
int analyze_average(const AnalyzeOptions& o);

}  // namespace rodpile::analysis
