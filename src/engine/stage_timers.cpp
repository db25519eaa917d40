#include "engine/stage_timers.hpp"

#include <chrono>

namespace rodpile::perf {

namespace {
bool g_enabled = false;
StageTimes g_times;
}  // namespace

void enable_stage_timers(bool on) { g_enabled = on; }
bool stage_timers_enabled() { return g_enabled; }
const StageTimes& stage_times() { return g_times; }
void reset_stage_times() { g_times = StageTimes{}; }

const char* stage_name(int stage) {
  static const char* const names[kNumStages] = {"neighbor", "pairs", "gather_floor", "health", "backup"};
  return stage >= 0 && stage < kNumStages ? names[stage] : "?";
}

void add_stage_time(Stage s, double seconds) { g_times.seconds[s] += seconds; }

double now_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace rodpile::perf
