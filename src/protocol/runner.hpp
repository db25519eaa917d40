#pragma once
// A run is a list of stages (prepare, settle, collapse, dynamics, minimize) executed on one
// Simulation, with thermo log, trajectory frames, checkpoints, progress and summary.json.
// This is the one place that wires config, engine, I/O and analysis together.
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "config/config.hpp"

namespace rodpile {

struct RunOptions {
  std::string out_dir = "runs/rodpile";  ///< run directory (created)
  int threads = -1;                      ///< -1: take run.threads from the config
  std::string progress;                  ///< override output.progress when non-empty
  bool overwrite = false;   ///< a fresh run into a directory holding a run: its files are removed first
  bool break_lock = false;  ///< take the run directory's lock even from a holder that looks alive
};

/// Thrown when SIGINT/SIGTERM stopped a run after its checkpoint was written.
struct Interrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Thrown by resume_job for a run that has already finished (the CLI reports it, exit 0).
struct AlreadyFinished : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Start a run from scratch. Returns the summary (also written to out_dir/summary.json).
nlohmann::json run_job(const RunConfig& cfg, const RunOptions& opt);

/// A new run in opt.out_dir from the checkpoint `from` (a checkpoint file, or a run directory's
/// checkpoint.bin) with its config changed by `overrides` ("key = value" TOML lines, as --set):
/// the stage in progress continues at its stage time with the springs, slip accumulators and
/// forces of the checkpoint. With the checkpoint's own config it continues bitwise as its run
/// would. zero_velocities sets every velocity and angular momentum to zero first.
nlohmann::json branch_job(const std::string& from, const std::vector<std::string>& overrides,
                          const RunOptions& opt, bool zero_velocities = false);

/// Continue the run in dir from its checkpoint; bitwise identical to an uninterrupted run.
/// Refused, with the reason, when dir is missing or not a directory, holds no checkpoint (the run
/// stopped before its first one) or is locked by a live writer; a finished run is reported as
/// such and left alone. An edited config.toml may change only output.*, run.threads and the
/// t_max / until_rest of the current and later stages; any other change is refused with the diff.
nlohmann::json resume_job(const std::string& dir, RunOptions opt);

/// SIGINT / SIGTERM set a flag that the stage loops poll; they checkpoint and stop cleanly.
void install_signal_handlers();
/// For tests: request a stop as if a signal had arrived after `steps` more MD steps (-1: never).
void request_stop_after_steps(long long steps);
/// For tests: after `steps` more MD steps, throw SimulatedCrash at once, writing nothing (no
/// checkpoint, no summary), as if the process had been killed there (-1: never).
void simulate_crash_after_steps(long long steps);
struct SimulatedCrash : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace rodpile
