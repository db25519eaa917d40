#pragma once
// A run is a list of stages (prepare, settle, collapse, dynamics, minimize) executed on one
// Simulation, with thermo log, trajectory frames, checkpoints, progress and summary.json.
// This is the one place that wires config, engine, I/O and analysis together.
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "config/config.hpp"

namespace rodpile {

class Simulation;

/// What a progress callback sees: one call per thermo row of a time-stepping stage (every
/// output.thermo_interval) and one at the end of every stage.
struct ProgressInfo {
  std::string stage;            ///< the stage's name
  int stage_index = 0;          ///< its index in run.stages
  int stages = 0;               ///< the number of stages
  std::int64_t step = 0;        ///< MD step of the whole run
  double time = 0;              ///< simulated time of the whole run [tau]
  double stage_time = 0;        ///< time since the stage started [tau]
  double t_max = 0;             ///< the stage's t_max [tau] (0 for prepare and minimize)
  double ke_per_rod = 0;        ///< translational + rotational kinetic energy per rod [k_n d^2]
  double max_speed = 0;         ///< largest rod speed [d/tau]
  std::int64_t contacts = 0;    ///< rod-rod contacts
  double sliding_fraction = 0;  ///< of the rod-rod contacts, at the Coulomb cap
  bool stage_done = false;      ///< true for the call at the stage's end
};

/// Called by the run; returning false stops it as SIGINT does (checkpoint, then Interrupted).
using ProgressCallback = std::function<bool(const ProgressInfo&)>;

struct RunOptions {
  std::string out_dir = "runs/rodpile";  ///< run directory (created)
  int threads = -1;                      ///< -1: take run.threads from the config
  std::string progress;                  ///< override output.progress when non-empty
  bool overwrite = false;        ///< a fresh run into a directory holding a run: its files are removed first
  bool break_lock = false;       ///< take the run directory's lock even from a holder that looks alive
  ProgressCallback on_progress;  ///< optional (the Python interface's progress callback)
};

/// Thrown when SIGINT/SIGTERM stopped a run after its checkpoint was written.
struct Interrupted : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Thrown by resume_job for a run that has already finished (the CLI reports it, exit 0).
struct AlreadyFinished : std::runtime_error {
  using std::runtime_error::runtime_error;
};

class Runner;

/// A run driven step by step (the Python interface; the CLI uses run_job and friends, which are
/// a Job run to its end). The constructors set up the run directory exactly as run_job,
/// resume_job and branch_job do, and take its lock for the Job's lifetime; run() goes on from
/// where the last call stopped, in memory, bitwise as one uninterrupted run.
class Job {
 public:
  /// A new run into opt.out_dir (refused when it holds one, unless opt.overwrite).
  static std::unique_ptr<Job> fresh(const RunConfig& cfg, const RunOptions& opt);
  /// The run in dir, continued from its checkpoint (resume_job's checks and refusals).
  static std::unique_ptr<Job> resume(const std::string& dir, RunOptions opt);
  /// A new run in opt.out_dir from a checkpoint (branch_job's semantics).
  static std::unique_ptr<Job> branch(const std::string& from, const std::vector<std::string>& overrides,
                                     const RunOptions& opt, bool zero_velocities = false);
  ~Job();
  Job(const Job&) = delete;
  Job& operator=(const Job&) = delete;

  /// Run on: all remaining stages; with until_stage, until the next stage of that name has ended;
  /// with max_steps >= 0, at most that many MD steps more (prepare and minimize always run
  /// whole; a budget that ends on a stage's last step stops after that stage's end). A stop
  /// short of the end writes the checkpoint and summary.json, so `rodpile run --resume` can
  /// continue it too. Returns the summary. Throws Interrupted on SIGINT/SIGTERM or when the
  /// progress callback returns false (a checkpoint is written first; run() may be called again).
  nlohmann::json run(std::int64_t max_steps = -1, const std::string& until_stage = "");
  bool finished() const;
  const nlohmann::json& summary() const;
  /// The current stage's name and index ("" and run.stages' size when finished) and its step.
  std::string stage() const;
  int stage_index() const;
  std::int64_t stage_step() const;
  /// The engine; null before the first stage has built it. Shared, so that what a caller holds
  /// stays valid memory when a stage (prepare) builds a new one.
  std::shared_ptr<Simulation> simulation() const;
  const RunConfig& config() const;
  const std::string& out_dir() const;
  /// Replace the progress callback (empty: none).
  void set_progress(ProgressCallback cb);

 private:
  explicit Job(std::unique_ptr<Runner> r);
  std::unique_ptr<Runner> r_;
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

/// The stages a run can have: run.stages' allowed names, each checked against the runner's table
/// of stage objects (throws for one the table lacks).
std::vector<std::string> stage_names();

/// SIGINT / SIGTERM set a flag that the stage loops poll; they checkpoint and stop cleanly.
void install_signal_handlers();
/// For tests: request a stop as if a signal had arrived after `steps` more MD steps, or FIRE
/// iterations inside the prepare stage's compression (-1: never).
void request_stop_after_steps(long long steps);
/// For tests: after `steps` more MD steps (or FIRE iterations inside the compression), throw
/// SimulatedCrash at once, writing nothing (no checkpoint, no summary), as if the process had
/// been killed there (-1: never).
void simulate_crash_after_steps(long long steps);
struct SimulatedCrash : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace rodpile
