#pragma once
// Sweep execution: the sweep directory, its manifest, local child processes and cluster exports.
//
// Layout (the same for local runs, Slurm and GNU parallel, so `rodpile sweep --aggregate` reads
// any of them):
//   DIR/sweep.json                    manifest: points -> parameters, status, exit codes (atomic)
//   DIR/runs/<id>/config.input.toml   the point's resolved config (base + its values)
//   DIR/runs/<id>/...                 the run directory of `rodpile run` (summary.json, log.txt, ...)
//   DIR/runs/<id>/stderr.txt          stderr of every attempt, each after a "=== ... ===" header
//   DIR/sweep.slurm, DIR/jobs.txt     cluster exports
//   DIR/aggregate/                    the aggregate tables
#include <string>
#include <vector>

#include "sweep/sweep_spec.hpp"

namespace rodpile::sweep {

/// What a point's run directory says about it.
enum class DiskState { Fresh, Resumable, Done };
/// Done: summary.json has top-level "status": "done"; Resumable: a checkpoint.bin; else Fresh.
DiskState disk_state(const std::string& run_dir);

/// Bookkeeping of one point in the manifest.
struct PointState {
  std::string status = "pending";  ///< pending | running | done | failed | interrupted
  int attempts = 0;
  int exit_code = 0;                     ///< of the last failed attempt
  std::vector<std::string> stderr_tail;  ///< last lines of the failed attempt's stderr
  double wall_s = 0;                     ///< wall time of the last attempt [s]
  std::string last_action;               ///< "run" or "resume"
};

struct ExecOptions {
  std::string out;                ///< the sweep directory
  int jobs = 1, threads = 1;      ///< concurrent runs and OpenMP threads of each
  std::string progress = "auto";  ///< auto | tty | plain | off
  std::string exe;                ///< the rodpile executable (default: this one, /proc/self/exe)
  bool retry_failed = true;       ///< run points recorded as failed again
  bool break_lock = false;        ///< take the sweep directory's lock from a holder on another host
};

/// Absolute path of the running executable.
std::string self_exe();

/// Create the directory layout and write every point's config.input.toml. A point directory that
/// already holds a different config.input.toml is an error (the sweep changed under it); nothing
/// is overwritten then. Returns the states, merged with an existing manifest.
std::vector<PointState> prepare_sweep_dir(const SweepSpec& spec, const ExecOptions& opt);

/// Write DIR/sweep.json atomically.
void write_manifest(const SweepSpec& spec, const ExecOptions& opt, const std::vector<PointState>& st);

/// Run every point that is not done (resuming those with a checkpoint) with opt.jobs concurrent
/// `rodpile run` children. SIGINT/SIGTERM are forwarded to the children as SIGTERM (they write a
/// checkpoint); the sweep then waits for them and returns. Returns 0 when every point is done,
/// 1 when some failed, 130 when interrupted.
int run_local(const SweepSpec& spec, const ExecOptions& opt);

/// DIR/sweep.slurm: a job array, one task per point (skip if done, --resume if checkpoint).
std::string export_slurm(const SweepSpec& spec, const ExecOptions& opt);
/// DIR/jobs.txt: one shell command line per point, for `parallel -j N < jobs.txt`.
std::string export_parallel(const SweepSpec& spec, const ExecOptions& opt);

/// The script texts (pure; paths as given).
std::string slurm_script(const SweepSpec& spec, const std::string& abs_dir, const std::string& exe,
                         int threads);
std::string parallel_jobs(const SweepSpec& spec, const std::string& abs_dir, const std::string& exe,
                          int threads);

}  // namespace rodpile::sweep
