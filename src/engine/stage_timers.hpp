#pragma once
// Process-wide wall-clock timers of the stages of Simulation::run, for the benchmarks
// (bench/whole_run.cpp). Off by default; when off each stage costs one predictable branch.
// Not meant for concurrent Simulations in different threads (the totals would mix).
namespace rodpile::perf {

// kPairs includes the rod pass (kick, drift, rod records), kGather the closing kick: they are
// fused into those passes (Simulation::compute_forces).
enum Stage { kNeighbor, kPairs, kGather, kHealth, kBackup, kNumStages };

struct StageTimes {
  double seconds[kNumStages] = {};
};

void enable_stage_timers(bool on);
bool stage_timers_enabled();
/// Accumulated seconds per stage since the last reset.
const StageTimes& stage_times();
void reset_stage_times();
const char* stage_name(int stage);
/// Add seconds to a stage (called by the engine).
void add_stage_time(Stage s, double seconds);
/// Monotonic clock [s].
double now_seconds();

}  // namespace rodpile::perf
