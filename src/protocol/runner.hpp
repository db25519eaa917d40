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
  bool overwrite = false;                ///< allow a fresh run into a directory holding a checkpoint
};

/// Thrown when SIGINT/SIGTERM stopped a run after its checkpoint was written.
struct Interrupted : std::runtime_error {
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
nlohmann::json resume_job(const std::string& dir, RunOptions opt);

/// SIGINT / SIGTERM set a flag that the stage loops poll; they checkpoint and stop cleanly.
void install_signal_handlers();
/// For tests: request a stop as if a signal had arrived after `steps` more MD steps (-1: never).
void request_stop_after_steps(long long steps);

}  // namespace rodpile
