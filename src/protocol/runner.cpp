#include "protocol/runner.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <numbers>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "analysis/orientation.hpp"
#include "analysis/outside.hpp"
#include "analysis/packing.hpp"
#include "config/law.hpp"
#include "core/version.hpp"
#include "engine/simulation.hpp"
#include "io/atomic_file.hpp"
#include "io/checkpoint.hpp"
#include "io/contacts_dump.hpp"
#include "io/dir_lock.hpp"
#include "io/dump.hpp"
#include "io/vtk.hpp"
#include "protocol/generate.hpp"
#include "protocol/prepare.hpp"
#include "run/run_dir.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace rodpile {
using namespace rodpile::io;

namespace {

std::atomic<bool> g_stop{false};
std::atomic<long long> g_stop_after{-1};
std::atomic<long long> g_crash_after{-1};

extern "C" void on_signal(int) { g_stop.store(true); }

double wall_now() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

std::string hms(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--:--";
  const long t = static_cast<long>(s);
  char b[32];
  std::snprintf(b, sizeof b, "%02ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  return b;
}

/// Terminal progress: one rewritten line on a TTY, a plain line every 30 s otherwise.
class Progress {
 public:
  explicit Progress(const std::string& mode) {
    const bool tty = isatty(fileno(stderr)) != 0;
    mode_ = mode == "auto" ? (tty ? "tty" : "plain") : mode;
  }
  /// t, t_max in simulated time; with dt_units false the extra text carries the iteration count.
  void update(const std::string& stage, double t, double t_max, double steps_per_s, const std::string& extra,
              bool dt_units = true) {
    if (mode_ == "off") return;
    const double now = wall_now();
    const double eta = steps_per_s > 0 ? (t_max - t) / (steps_per_s * dt_) : -1;
    char line[256];
    if (dt_units)
      std::snprintf(line, sizeof line, "[%s] t = %.1f / %.1f  %.0f steps/s  ETA %s  %s", stage.c_str(), t,
                    t_max, steps_per_s, hms(eta).c_str(), extra.c_str());
    else
      std::snprintf(line, sizeof line, "[%s] %s  %.0f it/s", stage.c_str(), extra.c_str(), steps_per_s);
    if (mode_ == "tty") {
      if (now - last_ < 0.2) return;
      std::fprintf(stderr, "\r%-110s", line);
      dirty_ = true;
    } else {
      if (now - last_ < 30.0) return;
      std::fprintf(stderr, "%s\n", line);
    }
    last_ = now;
  }
  void message(const std::string& m) {
    if (dirty_) std::fprintf(stderr, "\n");
    dirty_ = false;
    if (mode_ != "off") std::fprintf(stderr, "%s\n", m.c_str());
  }
  void set_dt(double dt) { dt_ = dt; }
  void force_next() { last_ = 0; }

 private:
  std::string mode_;
  double last_ = 0;
  double dt_ = 1;
  bool dirty_ = false;
};

/// dir/name.
std::string in_dir(const std::string& dir, const char* name) { return dir + "/" + name; }

/// Remove the rows of a CSV log that a resumed run writes again: those after the checkpoint's
/// step (first column > step) and, with `redo`, those at the step itself (when stage_col >= 0,
/// only the rows of `stage` there: the previous stage's last row shares its step).
void truncate_csv_after(const std::string& path, double step, bool redo = false, int stage_col = -1,
                        const std::string& stage = "") {
  std::ifstream in(path);
  if (!in) return;
  std::string line, out;
  bool header = true;
  while (std::getline(in, line)) {
    if (header) {
      out += line + "\n";
      header = false;
      continue;
    }
    if (line.empty()) continue;
    const double s = std::stod(line.substr(0, line.find(',')));
    bool keep = s < step || (s == step && !redo);
    if (s == step && redo && stage_col >= 0) {
      std::stringstream ss(line);
      std::string f;
      for (int k = 0; k <= stage_col && std::getline(ss, f, ','); ++k) {
      }
      keep = f != stage;
    }
    if (keep) out += line + "\n";
  }
  in.close();
  write_file_atomic(path, std::string_view(out));
}

/// Files a run writes into its directory (besides traj/ and analysis/), removed by --overwrite.
bool is_run_output(const std::string& name) {
  using namespace rundir;
  for (const char* f : {kCheckpoint, kSummary, kThermo, kLog, kNout, kConfig, kFinal, kLastGood})
    if (name == f) return true;
  for (const std::string& st : allowed_stages())
    if (name == stage_dump(st) || name == stage_contacts(st)) return true;
  return false;
}

/// Temporary files of write_file_atomic ("<name>.tmp.<pid>") left by a killed process.
bool is_leftover_tmp(const std::string& name) {
  const auto k = name.rfind(".tmp.");
  return k != std::string::npos && k + 5 < name.size() &&
         std::all_of(name.begin() + static_cast<std::ptrdiff_t>(k + 5), name.end(),
                     [](unsigned char c) { return std::isdigit(c); });
}

/// The run directory's lock (dir must exist); a replaced or broken earlier lock is noted on stderr.
std::unique_ptr<DirLock> lock_run_dir(const std::string& dir, bool break_lock) {
  auto lock = std::make_unique<DirLock>(dir, "run directory", "rodpile run", break_lock);
  if (!lock->note().empty()) std::fprintf(stderr, "note: %s\n", lock->note().c_str());
  return lock;
}

/// Under the directory's lock no other rodpile writes there: every leftover temporary is dead.
void remove_leftover_tmps(const std::string& dir) {
  for (const std::string& d : {dir, in_dir(dir, rundir::kTraj)}) {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(d, ec))
      if (e.is_regular_file(ec) && is_leftover_tmp(e.path().filename().string())) fs::remove(e.path(), ec);
  }
}

using rundir::kNoutHeader;
using rundir::kThermoHeader;

/// A thermo.csv of an older version (fewer columns) rewritten in today's columns, the ones it
/// lacks as nan, so that a resumed run appends rows under a header that matches them.
void upgrade_thermo_csv(const std::string& path, const std::string& want_header) {
  std::ifstream in(path);
  std::string header;
  if (!in || !std::getline(in, header) || header + "\n" == want_header) return;
  const auto split = [](const std::string& line) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    return f;
  };
  const std::vector<std::string> have = split(header);
  std::string want_line(want_header);
  want_line.pop_back();
  const std::vector<std::string> want = split(want_line);
  std::vector<int> from;
  for (const auto& w : want) {
    const auto it = std::find(have.begin(), have.end(), w);
    from.push_back(it == have.end() ? -1 : static_cast<int>(it - have.begin()));
  }
  std::string out = want_header;
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    const std::vector<std::string> f = split(line);
    for (std::size_t k = 0; k < from.size(); ++k) {
      if (k) out += ',';
      out += from[k] >= 0 && static_cast<std::size_t>(from[k]) < f.size()
                 ? f[static_cast<std::size_t>(from[k])]
                 : "nan";
    }
    out += '\n';
  }
  in.close();
  write_file_atomic(path, std::string_view(out));
}

/// The engine's wall for [[walls]] table k (id k + 1; the floor is 0). move_t0: the simulation
/// time its move_stage started (infinite while it has not).
Wall wall_of(const WallSection& c, std::size_t k, double move_t0) {
  Wall w;
  w.id = static_cast<int>(k) + 1;
  w.name = c.name;
  w.shape = c.type == "plane" ? WallShape::plane : (c.type == "rect" ? WallShape::rect : WallShape::cone);
  w.edge_u = Vec3{c.edge[0], c.edge[1], c.edge[2]};
  w.half_u = 0.5 * c.size_u;
  w.half_v = 0.5 * c.size_v;
  w.origin = Vec3{c.point[0], c.point[1], c.point[2]};
  w.normal = Vec3{c.normal[0], c.normal[1], c.normal[2]};
  w.radius = c.radius;
  w.slope = c.type == "cone" ? c.slope : 0.0;
  if (c.z_lo) w.z_lo = *c.z_lo;
  if (c.z_hi) w.z_hi = *c.z_hi;
  w.law = law_params(c);
  w.velocity = Vec3{c.velocity[0], c.velocity[1], c.velocity[2]};
  if (!c.move_stage.empty() && std::isfinite(move_t0)) {
    w.move_start = move_t0 + c.move_delay;
    if (c.move_time) w.move_stop = w.move_start + *c.move_time;
  }
  return w;
}

/// The tube's wall id (after those of [[walls]], 1 .. 999).
constexpr int kTubeWallId = 1000;

/// The walls a config adds to the floor, as (engine id, name): [[walls]], then the tube.
std::vector<std::pair<int, std::string>> configured_walls(const RunConfig& cfg) {
  std::vector<std::pair<int, std::string>> out;
  for (std::size_t k = 0; k < cfg.walls.size(); ++k)
    out.emplace_back(static_cast<int>(k) + 1, cfg.walls[k].name);
  if (cfg.tube.diameter > 0.0) out.emplace_back(kTubeWallId, "tube");
  return out;
}

/// thermo.csv's header: rundir::kThermoHeader with the force on each configured wall (the force
/// the rods exert on it) before the last column, wall_s.
std::string thermo_header(const RunConfig& cfg) {
  std::string h(kThermoHeader);
  const auto walls = configured_walls(cfg);
  if (walls.empty()) return h;
  const std::size_t last = h.rfind(',');
  std::string cols;
  for (const auto& w : walls)
    for (const char* a : {"_fx", "_fy", "_fz"}) {
      cols += ",wall_";
      cols += w.second;
      cols += a;
    }
  return h.insert(last, cols);
}

/// The rods of st whose two cap spheres lie wholly inside the vertical cylinder of radius R about
/// (cx, cy): r + d/2 <= R at both backbone ends, the deepest points (physics/wall.hpp), and
/// between z_lo and z_hi: z_lo <= z -+ d/2 <= z_hi at both ends. Ids kept.
State carve_cylinder(const State& st, double cx, double cy, double R, double z_lo, double z_hi) {
  State out;
  out.box = st.box;
  out.shape = st.shape;
  const double h = st.shape.half_length(), r = st.shape.radius();
  for (std::size_t i = 0; i < st.size(); ++i) {
    const Vec3 u = st.axis(i);
    bool inside = true;
    for (const double s : {-h, h}) {
      const Vec3 e = st.pos[i] + s * u;
      inside = inside && std::hypot(e.x - cx, e.y - cy) + r <= R && e.z - r >= z_lo && e.z + r <= z_hi;
    }
    if (!inside) continue;
    out.add_rod(st.id[i], st.pos[i], st.quat[i]);
    out.vel.back() = st.vel[i];
    out.angmom.back() = st.angmom[i];
    out.image.back() = st.image[i];
  }
  out.step = st.step;
  out.time = st.time;
  return out;
}

/// A pause of Job::run inside a stage (its step budget ran out); the state stays in memory.
struct Paused {};

}  // namespace

class Runner;

/// One stage of a run: it runs on the run's engine (or, at a nonzero stage step, continues
/// there) and returns its results for summary.json. Every stage is an object of the table in
/// stage_named(); run.stages names them. A new stage is a class here and a row of that table.
class Stage {
 public:
  virtual ~Stage() = default;
  virtual json run(Runner& rn) const = 0;
  /// The stage's t_max [tau]; 0 for a stage that counts FIRE iterations instead of time.
  virtual double t_max(const RunConfig&) const { return 0.0; }
};

/// The stage of that name (config validation has refused any other).
const Stage& stage_named(const std::string& name);

/// An output that a time-stepping stage declares beside the run's own (its thermo row and
/// frame): fired at the stage's first step, every `interval` of stage time, and (at_end) at the
/// stage's last step when that is off its grid; inside the block of outputs that a failed write
/// redoes.
struct StageOutput {
  std::string key;      ///< the interval's config key (in messages)
  double interval = 0;  ///< [tau]; 0: only at the stage's first step
  bool at_end = false;
  std::function<void()> fire;
};

/// How a time-stepping stage advances: to t_max (stage time), or earlier at rest or at the
/// creep plateau when until_rest, with its own outputs.
struct StagePlan {
  double t_max = 0;
  bool until_rest = false;
  RestCriteria rest;
  std::vector<StageOutput> outputs;
  double rest_after = 0;  ///< stage time before which rest (or the plateau) does not end the stage [tau]
  /// An observable whose settling also ends the stage, whether or not until_rest (the collapse's
  /// f, collapse.f_window): at each multiple k level_window (stage time, k >= 2) its value is
  /// compared with the one at (k - 1) level_window; a change of at most level_change ends the stage.
  std::function<double()> level{};
  double level_window = 0;  ///< [tau]; 0 = off
  double level_change = 0;
};

class Runner {
  // The stages work on the run's engine and bookkeeping.
  friend class FireStage;
  friend class PrepareStage;
  friend class MinimizeStage;
  friend class SettleStage;
  friend class CollapseStage;
  friend class DynamicsStage;
  friend class LiftStage;

 public:
  Runner(RunConfig cfg, RunOptions opt)
      : cfg_(std::move(cfg)), opt_(std::move(opt)), progress_(progress_mode()) {
    progress_.set_dt(cfg_.integration.dt);
  }

  /// summary.json's "engines": the git hash of every engine that ran part of this run, in order,
  /// each once in a row (a resume under another build appends its own; "git" stays the first).
  /// Summaries from before the key start from their "git".
  void record_engine() {
    json engines = summary_.contains("engines") && summary_["engines"].is_array()
                       ? summary_["engines"]
                       : json::array({summary_.value("git", std::string(kGitHash))});
    if (engines.empty() || engines.back() != kGitHash) engines.push_back(kGitHash);
    summary_["engines"] = engines;
  }

  /// A new run's directory: locked, its config, summary and logs written.
  void setup_fresh() {
    take_fresh_directory();
    fs::create_directories(in_dir(opt_.out_dir, rundir::kTraj));
    write_file_atomic(in_dir(opt_.out_dir, rundir::kConfig), std::string_view(to_toml(cfg_)));
    summary_ = json::object();
    summary_["version"] = kVersion;
    summary_["git"] = kGitHash;
    summary_["engines"] = json::array({kGitHash});
    summary_["config"] = to_json(cfg_);
    summary_["stages"] = json::array();
    start_logs();
  }

  /// A new run in out_dir that starts from another run's checkpoint `c` under this Runner's
  /// config (the checkpoint's own, with overrides): the stage and stage step continue, the
  /// histories and forces are the checkpoint's, the files are new. `parent` lists the finished
  /// stages of the parent run (from its summary.json, may be empty); `info` goes to summary.json.
  void setup_branch(CheckpointData c, const json& parent, json info, bool zero_velocities) {
    take_fresh_directory();
    const RunConfig parent_cfg = parse_config_string(c.config_toml, "the checkpoint's config");
    const auto& st0 = parent_cfg.run.stages;
    const auto& st1 = cfg_.run.stages;
    if (c.stage_index >= static_cast<int>(st1.size()))
      throw InputError("the checkpoint is past the last of run.stages (" + std::to_string(st1.size()) +
                       " stages): nothing to continue; add a stage, e.g. --set 'run.stages=[" +
                       [&] {
                         std::string l;
                         for (const auto& x : st0) l += "\"" + x + "\", ";
                         return l;
                       }() +
                       "\"dynamics\"]'");
    for (int k = 0; k <= c.stage_index && k < static_cast<int>(st0.size()); ++k)
      if (st0[k] != st1[k])
        throw InputError("run.stages[" + std::to_string(k) + "] = \"" + st1[k] +
                         "\": a branch keeps the stages up to the checkpoint's (\"" + st0[k] + "\")");
    stage_index_ = c.stage_index;
    stage_step_ = c.stage_step;
    const double dt0 = parent_cfg.integration.dt, dt1 = cfg_.integration.dt;
    if (dt1 != dt0) {  // the stage's step count in the new step, so its clock (stage time) carries on
      const double k = static_cast<double>(stage_step_) * dt0 / dt1;
      if (std::fabs(k - std::round(k)) > 1e-6)
        throw InputError("integration.dt = " + std::to_string(dt1) + ": the checkpoint's stage time " +
                         std::to_string(static_cast<double>(stage_step_) * dt0) +
                         " is not a whole number of the new steps");
      stage_step_ = std::llround(k);
    }
    scalars_ = c.scalars;
    // The stage's timers count steps: the rest timer carries on in the new steps (so an unchanged
    // branch stops where its parent would); the creep plateau starts a new block, and forgets the
    // parent's last one, whose physics may differ.
    const double steps_ratio = dt0 / dt1;
    if (scalars_.count("rest_since") && scalars_["rest_since"] >= 0)
      scalars_["rest_since"] = std::round(scalars_["rest_since"] * steps_ratio);
    scalars_["plateau_sum"] = 0;
    scalars_["plateau_n"] = 0;
    scalars_["plateau_start"] = static_cast<double>(stage_step_);
    scalars_["plateau_prev"] = -1;
    scalars_.erase("stage_wall_s");
    scalars_.erase("run_wall_s");
    summary_ = json::object();
    summary_["version"] = kVersion;
    summary_["git"] = kGitHash;
    summary_["engines"] = json::array({kGitHash});
    summary_["config"] = to_json(cfg_);
    summary_["stages"] = parent.is_array() ? parent : json::array();
    info["time"] = c.state.time;
    info["step"] = c.state.step;
    info["stage"] = st1[c.stage_index];
    info["stage_time"] = static_cast<double>(stage_step_) * dt1;
    info["zero_velocities"] = zero_velocities;
    summary_["branch"] = info;
    write_file_atomic(in_dir(opt_.out_dir, rundir::kConfig), std::string_view(to_toml(cfg_)));
    fs::create_directories(in_dir(opt_.out_dir, rundir::kTraj));
    start_logs();
    if (st1[c.stage_index] == "collapse" && stage_step_ > 0)
      write_file_atomic(in_dir(opt_.out_dir, rundir::kNout), std::string_view(kNoutHeader));
    log("branch of " + info.value("from", std::string("a checkpoint")) + " at stage " + st1[c.stage_index] +
        " t = " + std::to_string(c.state.time) + (zero_velocities ? ", velocities set to zero" : ""));
    const State st = c.state;
    sim_ = std::make_shared<Simulation>(st, force_field(stage_name()), engine_options());
    sim_->restore(c);
    // restore() took the checkpoint's forces, evaluated under the parent's law: with a changed
    // law the first half-kick needs the new one's.
    if (!(parent_cfg.contact == cfg_.contact && parent_cfg.floor == cfg_.floor &&
          parent_cfg.walls == cfg_.walls && parent_cfg.gravity == cfg_.gravity))
      sim_->invalidate();
    if (zero_velocities) {
      State& m = sim_->mutable_state();
      for (std::size_t i = 0; i < m.size(); ++i) m.vel[i] = m.angmom[i] = Vec3{};
      sim_->invalidate();  // forces again at rest (the damping terms change)
    }
    resumed_ = true;
    write_summary();
  }

  /// Resume from the checkpoint `c`, read by resume_job under the directory's `lock` after it had
  /// checked the directory and the config against it.
  void setup_resume(const CheckpointData& c, std::unique_ptr<DirLock> lock) {
    lock_ = std::move(lock);
    stage_index_ = c.stage_index;
    stage_step_ = c.stage_step;
    scalars_ = c.scalars;
    run_wall_prior_ = scalars_.count("run_wall_s") ? scalars_.at("run_wall_s") : 0.0;
    std::ifstream in(in_dir(opt_.out_dir, rundir::kSummary));
    if (!in) throw InputError("cannot resume: " + opt_.out_dir + "/summary.json is missing");
    summary_ = json::parse(in, nullptr, false);
    if (!summary_.is_object())
      throw InputError("cannot resume: " + opt_.out_dir + "/summary.json is not valid JSON");
    if (summary_.value("error_kind", "") == "write") {  // a failed write, now resumed
      summary_.erase("status");
      summary_.erase("error");
      summary_.erase("error_kind");
    }
    record_engine();
    remove_leftover_tmps(opt_.out_dir);
    log("resuming at stage " + std::to_string(stage_index_) + " step " + std::to_string(stage_step_) +
        " (t = " + std::to_string(c.state.time) + ")");
    // The rows the resumed stage writes again: after the checkpoint, and at its step when the
    // stage starts there (its first row) or the step's outputs are redone (a failed write).
    const bool redo = stage_step_ == 0 || scalars_.count("redo_outputs");
    const double step = static_cast<double>(c.state.step);
    truncate_csv_after(in_dir(opt_.out_dir, rundir::kThermo), step, redo, 2, stage_name());
    upgrade_thermo_csv(in_dir(opt_.out_dir, rundir::kThermo), thermo_header(cfg_));
    truncate_csv_after(in_dir(opt_.out_dir, rundir::kNout), step, redo && stage_step_ > 0);
    sim_ = std::make_shared<Simulation>(c.state, force_field(stage_name()), engine_options());
    sim_->restore(c);
    resumed_ = true;
  }

 private:
  /// Lock out_dir (created) for a new run; with --overwrite clear an earlier run's files first,
  /// else refuse a directory that holds one.
  void take_fresh_directory() {
    fs::create_directories(opt_.out_dir);
    lock_ = lock_run_dir(opt_.out_dir, opt_.break_lock);
    if (opt_.overwrite) {
      std::error_code ec;
      for (const auto& e : fs::directory_iterator(opt_.out_dir)) {
        const std::string n = e.path().filename().string();
        if (n == "traj" || n == "analysis")
          fs::remove_all(e.path(), ec);
        else if (is_run_output(n))
          fs::remove(e.path(), ec);
        if (ec) throw WriteError("--overwrite: cannot remove " + e.path().string() + ": " + ec.message());
      }
    } else if (fs::exists(ckpt_path())) {
      throw InputError("run directory " + opt_.out_dir +
                       " already holds a checkpoint; continue it with `rodpile run --resume " + opt_.out_dir +
                       "`, start afresh with --overwrite (its files are removed) or choose another --out");
    } else if (fs::exists(in_dir(opt_.out_dir, rundir::kSummary))) {
      throw InputError("run directory " + opt_.out_dir +
                       " already holds a run (summary.json) without a checkpoint; start afresh with "
                       "--overwrite (its files are removed) or choose another --out");
    }
    remove_leftover_tmps(opt_.out_dir);
  }

  std::string progress_mode() const { return opt_.progress.empty() ? cfg_.output.progress : opt_.progress; }
  std::string ckpt_path() const { return in_dir(opt_.out_dir, rundir::kCheckpoint); }
  const std::string& stage_name() const { return cfg_.run.stages.at(stage_index_); }
  double stage_t_max(const std::string& name) const { return stage_named(name).t_max(cfg_); }

  void log(const std::string& m) {
    progress_.message(m);
    append_file(in_dir(opt_.out_dir, rundir::kLog), m + "\n");
  }

  /// New thermo.csv and log.txt (each written whole, so a failure names the file at once).
  void start_logs() {
    write_file_atomic(in_dir(opt_.out_dir, rundir::kThermo), thermo_header(cfg_));
    write_file_atomic(in_dir(opt_.out_dir, rundir::kLog),
                      "rodpile " + std::string(kVersion) + " (" + std::string(kGitHash) + ")\n");
  }

  EngineOptions engine_options() const {
    EngineOptions e;
    e.dt = cfg_.integration.dt;
    e.skin = cfg_.integration.skin;
    e.threads = opt_.threads >= 0 ? opt_.threads : cfg_.run.threads;
    e.allow_large_dt = cfg_.integration.allow_large_dt;
    e.max_overlap = cfg_.integration.max_overlap;
    return e;
  }

  ForceField force_field(const std::string& stage) const {
    ForceField ff;
    ff.pair = law_params(cfg_.contact);
    if (stage == "prepare" || stage == "minimize") return ff;
    ff.floor = law_params(cfg_.floor);
    ff.floor_enabled = cfg_.floor.enabled && scalars_.count("floor_z") > 0;
    ff.floor_z = ff.floor_enabled ? scalars_.at("floor_z") : 0.0;
    for (std::size_t k = 0; k < cfg_.walls.size(); ++k) {
      const WallSection& w = cfg_.walls[k];
      if (std::find(w.stages.begin(), w.stages.end(), stage) == w.stages.end()) continue;
      const auto t0 = scalars_.find("t0_" + w.move_stage);
      ff.walls.push_back(wall_of(w, k, t0 == scalars_.end() ? Wall::kUnbounded : t0->second));
    }
    if (const auto tube = tube_wall(stage)) ff.walls.push_back(*tube);
    const auto& d = cfg_.gravity.direction;
    ff.gravity = cfg_.gravity.g * Vec3{d[0], d[1], d[2]};
    return ff;
  }

  /// The tube in this stage: in settle from the carve on (its axis and the floor recorded), in
  /// lift while it rises (from the lift's start for lift_clear tau at tube.lift_speed, then it
  /// stays above the pile); none with lift_speed = 0 (removed for the lift) or no tube.
  std::optional<Wall> tube_wall(const std::string& stage) const {
    const TubeSection& tc = cfg_.tube;
    if (!(tc.diameter > 0.0) || !scalars_.count("tube_cx") || !scalars_.count("floor_z")) return std::nullopt;
    if (stage != "settle" && !(stage == "lift" && tc.lift_speed > 0.0)) return std::nullopt;
    Wall w;
    w.id = kTubeWallId;
    w.name = "tube";
    w.shape = WallShape::cone;
    w.origin = Vec3{scalars_.at("tube_cx"), scalars_.at("tube_cy"), scalars_.at("floor_z")};
    w.radius = 0.5 * tc.diameter;
    w.z_lo = scalars_.at("floor_z");  // the rim stands on the floor
    w.law = law_params(tc);
    if (stage == "lift" && scalars_.count("t0_lift") && scalars_.count("lift_clear")) {
      w.velocity = Vec3{0, 0, tc.lift_speed};
      w.move_start = scalars_.at("t0_lift");
      w.move_stop = w.move_start + scalars_.at("lift_clear");
    }
    return w;
  }

  State initial_state() {
    const SystemGeometry g = resolve_system(cfg_);
    scalars_["phi0"] = g.phi0;
    if (!cfg_.system.from.empty()) {
      log("reading initial state from " + cfg_.system.from);
      State st = read_initial_state(cfg_.system.from);
      st.time = 0;
      st.step = 0;
      return st;
    }
    const RodShape shape = RodShape::uniform(cfg_.system.diameter, cfg_.system.length, cfg_.system.mass);
    log("placing " + std::to_string(g.rods) + " rods of l = " + std::to_string(cfg_.system.length) +
        " at random in a " + std::to_string(g.lx) + " x " + std::to_string(g.ly) + " x " +
        std::to_string(g.lz) + " box (phi0 = " + std::to_string(g.phi0) + ")");
    return random_rods(g.rods, g.lx, g.ly, g.lz, shape, cfg_.run.seed);
  }

  /// The engine for an integrating stage, and (at its first step) the stage's start time, which
  /// walls that move from this stage's start count from (scalar t0_<stage>, kept in checkpoints).
  void ensure_sim(const std::string& stage) {
    if (!sim_) sim_ = std::make_shared<Simulation>(initial_state(), force_field(stage), engine_options());
    if (stage_step_ == 0) scalars_["t0_" + stage] = sim_->state().time;
  }

  /// The stages, with a failed write turned into a stop that names the file: the checkpoint of
  /// the step whose outputs failed is written when it still can be (see advance), else the last
  /// periodic one stays; summary.json records the error.
 public:
  /// The stages from where the run stands; with Job::run's stop conditions (an MD step budget,
  /// -1: none; the stage after whose end to stop, "": none) it may stop short, at a pause.
  json loop(std::int64_t budget = -1, const std::string& until_stage = "") {
    if (!broken_.empty()) throw InputError(broken_);
    if (stage_index_ >= static_cast<int>(cfg_.run.stages.size())) return summary_;
    budget_ = budget;
    until_stage_ = until_stage;
    pause_pending_ = false;
    if (continued_) {  // the wall clocks of a run continued in memory skip the pause
      wall_start_ = wall_now();
      continued_ = false;
    }
    try {
      return loop_stages();
    } catch (const Interrupted&) {
      if (boundary_stop_) {  // between two stages: note_pause(false) is done
        boundary_stop_ = false;
        throw;
      }
      const std::string& st = stage_name();
      if (st == "prepare" || st == "minimize")
        broken_ = "the run was interrupted inside its " + st + " stage, which cannot continue in memory: " +
                  (fs::exists(ckpt_path()) ? "resume it from its directory (rodpile run --resume " +
                                                 opt_.out_dir + ") or start it afresh"
                                           : std::string("start it afresh (it has no checkpoint yet)"));
      else
        note_pause(true);
      throw;
    } catch (const BlowUpError& e) {
      broken_ = std::string("the run failed: ") + e.what();
      throw;
    } catch (const WriteError& e) {
      broken_ = std::string("the run stopped on a failed write (") + e.what() +
                "): resume it from its directory (rodpile run --resume " + opt_.out_dir + ")";
      std::string what = e.what(), after;
      if (sim_ && in_outputs_ && stage_step_ > 0) {
        in_outputs_ = false;
        scalars_["redo_outputs"] = 1;
        try {
          write_checkpoint_now();
          after = "; checkpoint written at step " + std::to_string(sim_->state().step) +
                  ": make room (or fix the file) and continue with `rodpile run --resume " + opt_.out_dir +
                  "`";
        } catch (const std::exception& e2) {
          after = std::string("; the checkpoint could not be written either (") + e2.what() + ")";
        }
      } else {
        after =
            "; the run continues from its last checkpoint with `rodpile run --resume " + opt_.out_dir + "`";
      }
      try {
        summary_["status"] = "failed";
        summary_["error"] = what;
        summary_["error_kind"] = "write";
        write_summary();
      } catch (const std::exception&) {  // the disk is full: the message below still says why
      }
      throw WriteError("cannot write an output: " + what + after);
    }
  }

 private:
  /// The bookkeeping of a stop that the next loop() continues in memory: inside a stage
  /// (its wall clock carries on) or at a stage's end.
  void note_pause(bool inside_stage) {
    if (inside_stage) scalars_["stage_wall_s"] = stage_wall();
    resumed_ = inside_stage;
    run_wall_prior_ = run_wall();
    continued_ = true;
  }

  /// The progress callback, if any; false: it asked the run to stop.
  bool notify(const std::string& name, int index, std::int64_t step_in_stage, double t_max, bool done) {
    if (!opt_.on_progress || !sim_) return true;
    const Thermo t = sim_->thermo();
    ProgressInfo p;
    p.stage = name;
    p.stage_index = index;
    p.stages = static_cast<int>(cfg_.run.stages.size());
    p.step = t.step;
    p.time = t.time;
    p.stage_time = done && (name == "prepare" || name == "minimize")
                       ? 0.0
                       : static_cast<double>(step_in_stage) * cfg_.integration.dt;
    p.t_max = t_max;
    p.ke_per_rod =
        (t.ke_trans + t.ke_rot) / static_cast<double>(std::max<std::size_t>(1, sim_->state().size()));
    p.max_speed = t.max_speed;
    p.contacts = t.contacts;
    p.sliding_fraction = t.sliding_fraction;
    p.stage_done = done;
    return opt_.on_progress(p);
  }

 public:
  // What Job reads.
  const json& summary() const { return summary_; }
  int stage_index() const { return stage_index_; }
  std::int64_t stage_step() const { return stage_step_; }
  bool finished() const { return stage_index_ >= static_cast<int>(cfg_.run.stages.size()); }
  std::shared_ptr<Simulation> simulation() const { return sim_; }
  const RunConfig& config() const { return cfg_; }
  const RunOptions& options() const { return opt_; }
  void set_progress(ProgressCallback cb) { opt_.on_progress = std::move(cb); }

 private:
 public:
  /// Usable for another Job::run: throws the reason when not (a failure, an interrupted prepare).
  void check_usable() const {
    if (!broken_.empty()) throw InputError(broken_);
  }

 private:
  json loop_stages() {
    install_signal_handlers();
    while (stage_index_ < static_cast<int>(cfg_.run.stages.size())) {
      const std::string name = stage_name();
      // Wall time of the stage over every process that ran part of it (a resumed stage adds
      // the checkpointed time of the earlier ones, and its own start-up: reading the checkpoint).
      stage_wall_prior_ = resumed_ && scalars_.count("stage_wall_s") ? scalars_.at("stage_wall_s") : 0.0;
      stage_w0_ = resumed_ ? wall_start_ : wall_now();
      json res;
      try {
        res = run_stage(name);
      } catch (const Paused&) {  // Job::run's step budget ran out inside the stage
        note_pause(true);
        write_checkpoint_now();
        write_summary();
        return summary_;
      } catch (const BlowUpError& e) {
        json fail{{"name", name}, {"status", "failed"}, {"error", e.what()}};
        summary_["stages"].push_back(fail);
        summary_["status"] = "failed";
        summary_["wall_s"] = run_wall();
        write_summary();
        if (sim_) write_dump(in_dir(opt_.out_dir, rundir::kLastGood), sim_->state());
        log(std::string("error: ") + e.what());
        throw;
      }
      res["name"] = name;
      res["status"] = "done";
      res["wall_s"] = res.value("wall_s", 0.0) + stage_wall();
      res["steps"] = stage_step_;
      res["end_time"] = sim_->state().time;
      // The dumps first: a failed write leaves no entry that a resumed stage would add again.
      write_file_atomic(opt_.out_dir + "/" + rundir::stage_dump(name),
                        std::string_view(format_dump_frame(sim_->state())));
      write_file_atomic(opt_.out_dir + "/" + rundir::stage_contacts(name),
                        std::string_view(format_contacts_frame(contact_frame())));
      summary_["stages"].push_back(res);
      log("stage " + name + " done: " + res.dump());
      const std::int64_t steps_done = stage_step_;
      ++stage_index_;
      stage_step_ = 0;
      resumed_ = false;
      stage_wall_prior_ = 0.0;  // the next stage's clock starts here
      stage_w0_ = wall_now();
      write_checkpoint_now();
      write_summary();
      // A stop asked for at the stage's last step (deferred so that the stage could end), or by
      // the callback at its end, stops here, between stages; after the last stage the run ends.
      const bool callback_stop = !notify(name, stage_index_ - 1, steps_done, stage_t_max(name), true);
      const bool stop = callback_stop || stop_pending_ || g_stop.load();
      const bool by_callback = callback_stop || stop_by_callback_;
      stop_pending_ = stop_by_callback_ = false;
      if (stop && !finished()) {
        note_pause(false);
        boundary_stop_ = true;
        throw Interrupted(std::string(by_callback ? "stopped by the progress callback" : "interrupted") +
                          " at the end of stage " + name +
                          "; checkpoint written. Continue with: rodpile run "
                          "--resume " +
                          opt_.out_dir);
      }
      if (!finished() && (pause_pending_ || name == until_stage_)) {
        note_pause(false);
        return summary_;
      }
    }
    summary_["status"] = "done";
    summary_["wall_s"] = run_wall();
    summary_["N"] = sim_ ? sim_->state().size() : 0;
    write_summary();
    if (sim_)
      write_file_atomic(in_dir(opt_.out_dir, rundir::kFinal),
                        std::string_view(format_dump_frame(sim_->state())));
    return summary_;
  }

  void write_summary() {
    write_file_atomic(in_dir(opt_.out_dir, rundir::kSummary), std::string_view(summary_.dump(2)));
  }

  /// A checkpoint inside the prepare stage's compression, before a FIRE iteration: where the
  /// compression stands (scalars compress_*, fire_*) and FIRE's velocities v and angular
  /// velocities w in the rods' vel and angmom slots (at rest otherwise; docs/checkpoints.md).
  void prepare_checkpoint(const CompressProgress& at, const FireState& f, double trials_per_rod) {
    scalars_["compress_phi"] = at.phi;
    scalars_["compress_last"] = at.last ? 1.0 : 0.0;
    scalars_["compress_phi_jam"] = at.phi_jam;
    scalars_["compress_fire_steps"] = static_cast<double>(at.fire_steps);
    scalars_["compress_steps_done"] = static_cast<double>(at.steps_done);
    scalars_["compress_trials_per_rod"] = trials_per_rod;
    scalars_["fire_dt"] = f.dt;
    scalars_["fire_alpha"] = f.alpha;
    scalars_["fire_since_negative"] = f.since_negative;
    scalars_["fire_steps"] = static_cast<double>(f.steps);
    stage_step_ = at.fire_steps + f.steps;
    write_checkpoint_now(&f);
    write_summary();  // the first one of the run: resume reads it
  }

  void write_checkpoint_now(const FireState* fire = nullptr) {
    CheckpointData c = sim_->checkpoint();
    if (fire) {
      c.state.vel = fire->v;
      c.state.angmom = fire->w;
    }
    c.config_toml = to_toml(cfg_);
    c.stage_index = stage_index_;
    c.stage_step = stage_step_;
    c.scalars = scalars_;
    c.scalars["stage_wall_s"] = stage_wall();
    c.scalars["run_wall_s"] = run_wall();
    c.rng_state = {cfg_.run.seed};
    write_checkpoint(ckpt_path(), c);
    last_ckpt_wall_ = wall_now();
  }

  json run_stage(const std::string& name) { return stage_named(name).run(*this); }

  struct RestState {
    bool at_rest = false;
    bool plateau = false;  ///< the creep plateau was reached (RestCriteria::plateau_window)
    double ke_per_rod = 0, max_speed = 0;
    double plateau_ke = -1;      ///< mean KE per rod of the last finished plateau window (-1: none yet)
    bool level_settled = false;  ///< StagePlan::level changed by at most level_change over a window
    double level_step = -1;      ///< its change over the last finished window (-1: none yet)
  };

  /// Integrate the current stage up to t_max (stage time), optionally until at rest. Handles thermo,
  /// frames, periodic callbacks, checkpoints, signals and progress. Returns the final rest state.
  RestState advance(const std::string& name, const StagePlan& plan) {
    const double t_max = plan.t_max;
    const bool until_rest = plan.until_rest;
    const RestCriteria& rest = plan.rest;
    const double dt = cfg_.integration.dt;
    // The config refuses durations below one step or beyond 2^53 steps; this guards the
    // conversion itself (a wrapped llround would end a stage at once or dump every step).
    auto steps_of = [dt, &name](double t, const char* key) -> std::int64_t {
      if (!(t > 0)) return 0;
      const double k = t / dt;
      if (!(k >= 0.5 && k <= 9007199254740992.0))
        throw InputError(name + ": " + key + " = " + std::to_string(t) + " is " + std::to_string(k) +
                         " steps of integration.dt = " + std::to_string(dt) + ", outside [1, 2^53]");
      return std::llround(k);
    };
    const std::int64_t nmax = steps_of(t_max, "t_max");
    // The outputs: the run's thermo row and frame (first: the progress callback follows the
    // thermo row), then the stage's own, each on its own grid of steps.
    std::vector<StageOutput> outs{
        {"output.thermo_interval", cfg_.output.thermo_interval, true, [&] { thermo_line(name); }},
        {"output.dump_interval", cfg_.output.dump_interval, true, [&] { write_frame(); }}};
    outs.insert(outs.end(), plan.outputs.begin(), plan.outputs.end());
    std::vector<std::int64_t> every;
    for (const StageOutput& o : outs) every.push_back(steps_of(o.interval, o.key.c_str()));
    const std::int64_t thermo_every = every[0];
    const std::int64_t dump_every = every[1];
    const std::int64_t rest_every = steps_of(rest.check_interval, "check_interval");
    const std::int64_t ckpt_every = steps_of(cfg_.output.checkpoint_every, "output.checkpoint_every");
    const std::int64_t window = steps_of(rest.window, "rest_window");
    // Slip windows: the contacts' slip accumulators are zeroed slip_window before each frame on
    // the dump grid (at the frame itself when the window is the whole interval), so each contact
    // dump holds the slip of the last slip_window (docs/analysis.md). 0: never zeroed.
    const std::int64_t slip_w =
        dump_every > 0 ? std::min(steps_of(cfg_.output.slip_window, "output.slip_window"), dump_every) : 0;
    const std::int64_t slip_offset = slip_w > 0 ? (dump_every - slip_w) % dump_every : -1;
    const auto next_slip_reset = [&](std::int64_t s0) {  // first reset step > s0
      std::int64_t r = s0 / dump_every * dump_every + slip_offset;
      return r > s0 ? r : r + dump_every;
    };
    const std::int64_t chunk_max = 200;
    const std::int64_t plateau_every = steps_of(rest.plateau_window, "plateau_window");
    const std::int64_t rest_from = steps_of(plan.rest_after, "rest_after");
    const std::int64_t level_every = plan.level ? steps_of(plan.level_window, "f_window") : 0;
    if (stage_step_ == 0) {
      scalars_["rest_since"] = -1;
      if (level_every > 0) scalars_["level_prev"] = plan.level();
      // The creep plateau's running block: KE sum, samples, start step, previous block's mean.
      scalars_["plateau_sum"] = 0;
      scalars_["plateau_n"] = 0;
      scalars_["plateau_start"] = 0;
      scalars_["plateau_prev"] = -1;
      for (const StageOutput& o : outs) o.fire();  // each enabled one (an interval > 0) writes
      if (slip_offset == 0) sim_->reset_slip();    // the window is the whole frame interval
    }
    RestState rs;
    if (stage_step_ == 0) {
      for (const char* k : {"rest_ke", "rest_vmax", "rest_at", "rest_plateau", "rest_plateau_ke",
                            "rest_level", "rest_level_step"})
        scalars_.erase(k);
    } else {  // a stage continued (a pause, a resume): its last rest test
      const auto get = [&](const char* k, double d) {
        const auto it = scalars_.find(k);
        return it == scalars_.end() ? d : it->second;
      };
      rs.ke_per_rod = get("rest_ke", 0.0);
      rs.max_speed = get("rest_vmax", 0.0);
      rs.at_rest = get("rest_at", 0.0) != 0.0;
      rs.plateau = get("rest_plateau", 0.0) != 0.0;
      rs.plateau_ke = get("rest_plateau_ke", -1.0);
      rs.level_settled = get("rest_level", 0.0) != 0.0;
      rs.level_step = get("rest_level_step", -1.0);
    }
    double w_last = wall_now();
    std::int64_t s_last = stage_step_;
    // Everything that happens after the steps up to stage_step_: outputs, slip reset, rest and
    // plateau tests, checkpoint, stop request, progress. Returns true when the stage is over.
    // An output that cannot be written stops the run from inside the outputs, before any state
    // or timer is touched; the checkpoint then written asks the resumed run to do this step's
    // block again (scalar redo_outputs), so the resumed files equal an uninterrupted run's.
    auto after_steps = [&]() -> bool {
      auto hit = [&](std::int64_t e) { return e > 0 && stage_step_ % e == 0; };
      in_outputs_ = true;
      const bool thermo_row = hit(thermo_every);
      for (std::size_t k = 0; k < outs.size(); ++k)
        if (hit(every[k])) outs[k].fire();
      in_outputs_ = false;
      const bool callback_stop = thermo_row && !notify(name, stage_index_, stage_step_, t_max, false);
      if (slip_offset >= 0 && stage_step_ % dump_every == slip_offset) sim_->reset_slip();
      if (hit(rest_every) || stage_step_ == nmax) {
        const State& st = sim_->state();
        rs.ke_per_rod =
            (st.kinetic_translational() + st.kinetic_rotational()) / std::max<std::size_t>(1, st.size());
        rs.max_speed = 0;
        for (const auto& v : st.vel) rs.max_speed = std::max(rs.max_speed, norm(v));
        const bool quiet = rs.ke_per_rod < rest.ke && rs.max_speed < rest.speed;
        if (!quiet)
          scalars_["rest_since"] = -1;
        else if (scalars_["rest_since"] < 0)
          scalars_["rest_since"] = static_cast<double>(stage_step_);
        rs.at_rest = quiet && stage_step_ - static_cast<std::int64_t>(scalars_["rest_since"]) >= window;
        if (plateau_every > 0) {
          scalars_["plateau_sum"] += rs.ke_per_rod;
          scalars_["plateau_n"] += 1;
          if (stage_step_ - static_cast<std::int64_t>(scalars_["plateau_start"]) >= plateau_every) {
            const double mean = scalars_["plateau_sum"] / scalars_["plateau_n"];
            const auto pv = scalars_.find("plateau_prev");  // absent in checkpoints before it existed
            const double prev = pv == scalars_.end() ? -1.0 : pv->second;
            // "No longer falling": a rise counts too; the ceiling plateau_ke keeps a burst of
            // rearrangement above it from ending the stage.
            rs.plateau = until_rest && prev >= 0 && mean <= rest.plateau_ke &&
                         mean >= (1.0 - rest.plateau_drop) * prev;
            rs.plateau_ke = mean;
            scalars_["rest_plateau_ke"] = mean;
            scalars_["plateau_prev"] = mean;
            scalars_["plateau_sum"] = 0;
            scalars_["plateau_n"] = 0;
            scalars_["plateau_start"] = static_cast<double>(stage_step_);
          }
        }
        if (stage_step_ < rest_from) rs.at_rest = rs.plateau = false;  // e.g. the tube still rises
        // The rest state in the checkpoint too, for a run resumed at the stage's last step.
        scalars_["rest_ke"] = rs.ke_per_rod;
        scalars_["rest_vmax"] = rs.max_speed;
        scalars_["rest_at"] = rs.at_rest;
        scalars_["rest_plateau"] = rs.plateau;
      }
      if (level_every > 0 && stage_step_ % level_every == 0) {
        const double v = plan.level();
        rs.level_step = std::fabs(v - scalars_["level_prev"]);
        // From the second window on: the first holds the transient (f = 0 until rods reach the
        // box's edge), so a stage ends no earlier than 2 level_window.
        rs.level_settled =
            stage_step_ >= std::max(rest_from, 2 * level_every) && rs.level_step <= plan.level_change;
        scalars_["level_prev"] = v;
        scalars_["rest_level"] = rs.level_settled;
        scalars_["rest_level_step"] = rs.level_step;
      }
      const bool ends = (until_rest && (rs.at_rest || rs.plateau)) || rs.level_settled;
      const bool stage_over = ends || stage_step_ >= nmax;
      // A stop asked for at a step that ends the stage waits for the stage's end (loop_stages).
      if (stage_over && (g_stop.load() || callback_stop)) {
        stop_pending_ = true;
        stop_by_callback_ = stop_by_callback_ || callback_stop;
      }
      const bool stop_now = !stage_over && (g_stop.load() || callback_stop);
      if (hit(ckpt_every) || stop_now ||
          (cfg_.output.checkpoint_interval > 0 &&
           wall_now() - last_ckpt_wall_ > cfg_.output.checkpoint_interval))
        write_checkpoint_now();
      if (stop_now) {
        write_summary();
        throw Interrupted(std::string(callback_stop ? "stopped by the progress callback" : "interrupted") +
                          " in stage " + name + " at step " + std::to_string(sim_->state().step) +
                          "; checkpoint written. Continue with: rodpile run --resume " + opt_.out_dir);
      }
      if (budget_ == 0) {  // Job::run's step budget is spent: pause here, or after the stage's end
        budget_ = -1;
        if (stage_over)
          pause_pending_ = true;
        else
          throw Paused{};
      }
      const double now = wall_now();
      if (now - w_last > 0.5) {
        const double rate = static_cast<double>(stage_step_ - s_last) / (now - w_last);
        char b[128];
        std::snprintf(b, sizeof b, "KE/N %.2e  vmax %.2e", rs.ke_per_rod, rs.max_speed);
        progress_.update(name, stage_step_ * dt, t_max, rate, b);
        w_last = now;
        s_last = stage_step_;
      }
      return ends;
    };
    bool over = stage_step_ > 0 && ((until_rest && (rs.at_rest || rs.plateau)) || rs.level_settled);
    if (scalars_.erase("redo_outputs") && stage_step_ > 0) over = after_steps();
    while (!over && stage_step_ < nmax) {
      std::int64_t next = std::min(nmax, stage_step_ + chunk_max);
      for (std::int64_t e : every)
        if (e > 0) next = std::min(next, (stage_step_ / e + 1) * e);
      for (std::int64_t e : {rest_every, ckpt_every, level_every})
        if (e > 0) next = std::min(next, (stage_step_ / e + 1) * e);
      if (slip_offset >= 0) next = std::min(next, next_slip_reset(stage_step_));
      std::int64_t n = next - stage_step_;
      const long long after = g_stop_after.load();
      if (after >= 0 && after < n) n = std::max<long long>(after, 0);
      if (const long long crash = g_crash_after.load(); crash >= 0 && crash < n) n = crash;
      if (budget_ >= 0 && budget_ < n) n = budget_;
      if (n > 0) sim_->run(n);
      stage_step_ += n;
      if (budget_ >= 0) budget_ -= n;
      if (after >= 0) {
        g_stop_after.store(after - n);
        if (after - n <= 0) g_stop.store(true);
      }
      if (const long long crash = g_crash_after.load(); crash >= 0) {
        g_crash_after.store(crash - n);
        if (crash - n <= 0) {
          g_crash_after.store(-1);
          throw SimulatedCrash("simulated crash at step " + std::to_string(sim_->state().step));
        }
      }
      over = after_steps();
    }
    for (std::size_t k = 0; k < outs.size(); ++k)
      if (outs[k].at_end && !hit_last(every[k])) outs[k].fire();
    return rs;
  }

  bool hit_last(std::int64_t e) const { return e > 0 && stage_step_ % e == 0; }

  /// The contacts of the current state, as the contact dumps store them.
  ContactFrame contact_frame() const {
    const State& st = sim_->state();
    ContactFrame cf;
    cf.step = st.step;
    cf.time = st.time;
    cf.box = st.box;
    cf.contacts = sim_->contacts();
    return cf;
  }

  void write_frame() {
    if (cfg_.output.dump_interval <= 0) return;
    const State& st = sim_->state();
    // A stage starts where the previous one ended: keep that frame (e.g. the settled contacts
    // across the periodic y boundary) instead of overwriting it with the next stage's view.
    if (st.step == last_frame_step_) return;
    last_frame_step_ = st.step;
    const bool gz = cfg_.output.dump_gzip;
    write_dump(opt_.out_dir + "/" + rundir::frame_file(st.step, gz), st);
    if (cfg_.output.vtk) {  // ParaView groups traj/frame.*.vtp into one time series
      std::string vtp = rundir::frame_file(st.step, false);
      vtp.replace(vtp.size() - 5, 5, ".vtp");
      write_vtp(opt_.out_dir + "/" + vtp, st, VtkGeometry::Centres);
      if (!sim_->walls().empty())  // traj/walls.<step>.vtp: where the walls are at this frame
        write_walls_vtp(opt_.out_dir + "/" + vtp.replace(vtp.find("frame."), 6, "walls."), sim_->walls(),
                        st.box, st.time);
    }
    if (cfg_.output.contacts)
      write_contacts_dump(opt_.out_dir + "/" + rundir::contacts_file(st.step, gz), contact_frame());
  }

  void thermo_line(const std::string& name) {
    if (cfg_.output.thermo_interval <= 0) return;
    const Thermo t = sim_->thermo();
    char b[512];
    std::snprintf(b, sizeof b, "%lld,%.10g,%s,%.10g,%.10g,%.10g,%lld,%lld,%.6g,%.6g,%.6g,%.6g,%.6g",
                  static_cast<long long>(t.step), t.time, name.c_str(), t.ke_trans, t.ke_rot, t.elastic,
                  static_cast<long long>(t.contacts), static_cast<long long>(t.floor_contacts),
                  t.sliding_fraction, t.spring_cap_fraction, t.opening_fraction, t.max_overlap, t.max_speed);
    std::string line(b);
    for (const auto& cw : configured_walls(cfg_)) {  // 0 in stages a wall is absent from
      Vec3 f;
      for (const Thermo::WallLoad& w : t.walls)
        if (w.id == cw.first) f = w.force;
      std::snprintf(b, sizeof b, ",%.10g,%.10g,%.10g", f.x, f.y, f.z);
      line += b;
    }
    std::snprintf(b, sizeof b, ",%.3f\n", run_wall());
    line += b;
    append_file(in_dir(opt_.out_dir, rundir::kThermo), line);
  }

  /// The stage's end: which criterion stopped it ("rest", "plateau", "f_settled" or "t_max") and its
  /// state then.
  json rest_json(const RestState& rs) const {
    json j{
        {"at_rest", rs.at_rest},
        {"stop", rs.at_rest ? "rest" : (rs.plateau ? "plateau" : (rs.level_settled ? "f_settled" : "t_max"))},
        {"ke_per_rod", rs.ke_per_rod},
        {"max_speed", rs.max_speed}};
    if (rs.plateau_ke >= 0) j["plateau_ke_per_rod"] = rs.plateau_ke;
    if (rs.level_step >= 0) j["f_change_last_window"] = rs.level_step;
    return j;
  }

  RunConfig cfg_;
  RunOptions opt_;
  Progress progress_;
  std::unique_ptr<DirLock> lock_;
  json summary_;
  std::shared_ptr<Simulation> sim_;
  int stage_index_ = 0;
  std::int64_t stage_step_ = 0;
  std::map<std::string, double> scalars_;
  bool resumed_ = false;
  bool in_outputs_ = false;  ///< inside advance's outputs of one step (a failure there redoes them)
  // Job::run: the MD steps left to this call (-1: no limit), the stage after whose end it stops,
  // a pause due at the end of the current stage, a run continued in memory after a pause, and
  // why the run cannot go on in memory (non-empty after an interrupted prepare, a failure).
  std::int64_t budget_ = -1;
  std::string until_stage_;
  bool pause_pending_ = false;
  bool continued_ = false;
  std::string broken_;
  // A stop asked for at a step that ends its stage, carried out at the stage's end (and whether
  // the progress callback asked for it); a stop thrown there, between stages.
  bool stop_pending_ = false;
  bool stop_by_callback_ = false;
  bool boundary_stop_ = false;
  std::int64_t last_frame_step_ = -1;
  double last_ckpt_wall_ = wall_now();
  double wall_start_ = wall_now();
  // Wall seconds [s] of the earlier processes of a resumed run (checkpoint scalar run_wall_s) and
  // of the current stage (stage_wall_s), so that thermo.csv and summary.json count the whole run.
  double run_wall_prior_ = 0.0, stage_wall_prior_ = 0.0, stage_w0_ = wall_now();
  double run_wall() const { return run_wall_prior_ + (wall_now() - wall_start_); }
  double stage_wall() const { return stage_wall_prior_ + (wall_now() - stage_w0_); }
};

// ---- the stages ------------------------------------------------------------------------------

/// Shared by prepare and minimize: FIRE on the run's engine (prepare first builds the packing).
class FireStage : public Stage {
 protected:
  static MinimizeParams minimize_params(const MinimizeSection& m) {
    MinimizeParams p;
    p.max_overlap = m.max_overlap;
    p.force_tol = m.force_tol;
    p.max_steps = m.max_steps;
    p.dt_start = m.dt_init;
    p.dt_max = m.dt_max;
    p.n_min = static_cast<int>(m.n_min);
    p.f_inc = m.f_inc;
    p.f_dec = m.f_dec;
    p.alpha_start = m.alpha_start;
    p.f_alpha = m.f_alpha;
    return p;
  }

  /// prepare: a packing at phi0 by prepare.protocol (unless a state is given: then FIRE only);
  /// minimize: FIRE only. The compress protocol resumes mid-way from the checkpoints it writes
  /// inside its compression (bitwise); the others, and minimize, restart the stage from the last
  /// checkpoint.
  static json prepare_or_minimize(Runner& rn, const MinimizeSection& m, bool generate) {
    const double w0 = wall_now();
    const std::string label = generate ? "prepare" : "minimize";
    bool compressing = false;
    auto progress = [&](const MinimizeResult& x) {
      char b[160];
      std::snprintf(b, sizeof b, "FIRE step %lld  max overlap %.3g  max |F| %.3g",
                    static_cast<long long>(x.steps), x.max_overlap, x.max_force);
      rn.progress_.update(label, 0, 0, x.steps / std::max(1e-9, wall_now() - w0), b, false);
      // (The compression stops at its next iteration instead, after a checkpoint.)
      if (g_stop.load() && !compressing) throw Interrupted("interrupted during " + label);
    };
    const bool build = generate && !rn.sim_ && rn.cfg_.system.from.empty();
    // A checkpoint written inside the compression (prepare_checkpoint): go on from it.
    const bool resume_compress = generate && rn.sim_ && rn.scalars_.count("compress_phi");
    const PrepareSection& pp = rn.cfg_.prepare;
    compressing = resume_compress || (build && pp.protocol == "compress");
    json j;
    MinimizeResult r;
    if (compressing) {
      r = prepare_compress(rn, progress, j);
    } else if (build && pp.protocol == "pour") {
      r = prepare_pour(rn, j);
    } else if (build) {
      r = prepare_inflate(rn, progress, j);
    } else {
      rn.ensure_sim("minimize");
      rn.sim_->set_force_field(rn.force_field("prepare"));
      r = rn.sim_->minimize(minimize_params(m), progress);
      rn.stage_step_ = r.steps;
      if (generate) j["protocol"] = "minimise the given state";
    }
    const State& st = rn.sim_->state();
    j["minimizer_steps"] = rn.stage_step_;
    j["converged"] = r.converged;
    j["stop"] = stop_name(r.stop);
    j["max_overlap"] = r.max_overlap;
    j["energy"] = r.energy;
    j["max_force"] = r.max_force;
    j["max_torque"] = r.max_torque;
    j["N"] = st.size();
    j["overlaps"] = overlap_report(rn);
    if (generate) {
      j["phi0"] = static_cast<double>(st.size()) * st.shape.volume() / st.box.volume();
      j["box"] = {st.box.length(0), st.box.length(1), st.box.length(2)};
      j["orientation"] = orientation_report(st);
    }
    if (r.max_overlap > m.max_overlap) {
      char b[320];
      std::snprintf(b, sizeof b,
                    "warning: %s ended (%s criterion) with overlaps it could not remove: largest %.3g d "
                    "(target %.3g d), energy %.3g k_n d^2; phi0 is above what it can reach without "
                    "overlaps. Continuing, as the paper did (overlaps removed as much as possible)",
                    label.c_str(), stop_name(r.stop), r.max_overlap, m.max_overlap, r.energy);
      rn.log(b);
      j["overlaps_removed"] = false;
    } else {
      j["overlaps_removed"] = true;
    }
    return j;
  }

  /// Largest overlap and quantiles of the overlaps of the touching pairs [d].
  static json overlap_report(const Runner& rn) {
    std::vector<double> o;
    for (const ContactRecord& c : rn.sim_->contacts())
      if (c.id_j >= 0 && c.overlap > 0) o.push_back(c.overlap);
    std::sort(o.begin(), o.end());
    auto q = [&](double p) {
      return o.empty() ? 0.0 : o[std::min(o.size() - 1, static_cast<std::size_t>(p * (o.size() - 1) + 0.5))];
    };
    return json{
        {"touching_pairs", o.size()},
        {"per_rod", static_cast<double>(o.size()) / std::max<std::size_t>(1, rn.sim_->state().size())},
        {"q50", q(0.5)},
        {"q90", q(0.9)},
        {"q99", q(0.99)},
        {"max", o.empty() ? 0.0 : o.back()}};
  }

  /// Isotropy of the axes: 1 - 3 <cos^2 theta> (theta to z) with its standard error, nematic S,
  /// P(|cos theta|) in 10 bins and its chi^2 against uniform (9 degrees of freedom).
  static json orientation_report(const State& st) {
    const analysis::OrientationStats o = analysis::orientation_stats(st, 10);
    std::vector<Vec3> axes(st.size());
    for (std::size_t i = 0; i < st.size(); ++i) axes[i] = st.axis(i);
    json dens = json::array();
    for (int k = 0; k < o.n_bins; ++k) dens.push_back(o.density(k));
    return json{{"order_parameter", o.order_parameter()},
                {"order_parameter_error", o.order_parameter_error()},
                {"nematic_S", analysis::nematic_order(axes)},
                {"nematic_S_isotropic_scale", 1.0 / std::sqrt(std::max<std::size_t>(1, st.size()))},
                {"p_abs_cos", dens},
                {"chi2_uniform", analysis::isotropy_chi2(o)},
                {"chi2_dof", o.n_bins - 1}};
  }

  /// The scalars of a checkpoint inside the compression (Runner::prepare_checkpoint).
  static constexpr const char* kCompressScalars[] = {"compress_phi",
                                                     "compress_last",
                                                     "compress_phi_jam",
                                                     "compress_fire_steps",
                                                     "compress_steps_done",
                                                     "compress_trials_per_rod",
                                                     "fire_dt",
                                                     "fire_alpha",
                                                     "fire_since_negative",
                                                     "fire_steps"};

  /// Where the compression stood at the checkpoint the run was restored from: its scalars, and
  /// FIRE's velocities, which the checkpoint carries in the rods' velocity and angular-momentum
  /// slots (zeroed here: the minimisation's force field does not read them).
  static CompressResume compress_resume_point(Runner& rn) {
    for (const char* k : kCompressScalars)
      if (!rn.scalars_.count(k))
        throw InputError(std::string("cannot resume the prepare stage: its checkpoint lacks ") + k);
    CompressResume c;
    const auto& sc = rn.scalars_;
    c.where.phi = sc.at("compress_phi");
    c.where.last = sc.at("compress_last") != 0;
    c.where.phi_jam = sc.at("compress_phi_jam");
    c.where.fire_steps = static_cast<std::int64_t>(sc.at("compress_fire_steps"));
    c.where.steps_done = static_cast<std::int64_t>(sc.at("compress_steps_done"));
    c.fire.dt = sc.at("fire_dt");
    c.fire.alpha = sc.at("fire_alpha");
    c.fire.since_negative = static_cast<int>(sc.at("fire_since_negative"));
    c.fire.steps = static_cast<std::int64_t>(sc.at("fire_steps"));
    State& st = rn.sim_->mutable_state();
    c.fire.v = st.vel;
    c.fire.w = st.angmom;
    for (std::size_t i = 0; i < st.size(); ++i) st.vel[i] = st.angmom[i] = Vec3{};
    return c;
  }

  /// compress: RSA at phi_start in the box scaled up from the configured one, then compression.
  static MinimizeResult prepare_compress(Runner& rn,
                                         const std::function<void(const MinimizeResult&)>& progress,
                                         json& j) {
    const PrepareSection& pp = rn.cfg_.prepare;
    const SystemGeometry g = resolve_system(rn.cfg_);
    rn.scalars_["phi0"] = g.phi0;
    const RodShape shape =
        RodShape::uniform(rn.cfg_.system.diameter, rn.cfg_.system.length, rn.cfg_.system.mass);
    // finalize_config resolves prepare.phi_start (from start_contacts when not given).
    if (!pp.phi_start) throw std::logic_error("prepare.phi_start is not resolved");
    const double phi_start = std::min(g.phi0, *pp.phi_start);
    const double s = std::cbrt(g.phi0 / phi_start);
    std::optional<CompressResume> from;
    double trials_per_rod = 0;
    if (rn.sim_ && rn.scalars_.count("compress_phi")) {
      from = compress_resume_point(rn);
      trials_per_rod = rn.scalars_.at("compress_trials_per_rod");
      char b[240];
      std::snprintf(b, sizeof b,
                    "prepare: going on with the compression from its checkpoint at phi = %.5f, FIRE "
                    "iteration %lld of that step (%lld compression steps done)",
                    from->where.phi, static_cast<long long>(from->fire.steps),
                    static_cast<long long>(from->where.steps_done));
      rn.log(b);
    } else {
      std::int64_t trials = 0;
      const double w0 = wall_now();
      State st = rsa_rods(g.rods, s * g.lx, s * g.ly, s * g.lz, shape, rn.cfg_.run.seed, 1000000, &trials);
      trials_per_rod = static_cast<double>(trials) / static_cast<double>(std::max<std::int64_t>(1, g.rods));
      char b[320];
      std::snprintf(b, sizeof b,
                    "prepare: %lld rods of l = %g placed by random sequential addition at phi = %.4g "
                    "(%.3g trials per rod, %.1f s); compressing to phi0 = %.4g in steps of %.3g %%",
                    static_cast<long long>(g.rods), rn.cfg_.system.length, phi_start, trials_per_rod,
                    wall_now() - w0, g.phi0, 100 * pp.growth);
      rn.log(b);
      rn.sim_ = std::make_shared<Simulation>(std::move(st), rn.force_field("prepare"), rn.engine_options());
    }
    // Checkpoints inside the compression, before a FIRE iteration: every
    // output.checkpoint_interval of wall time and on a stop request (SIGINT/SIGTERM), so that a
    // long compression above jamming loses at most that much work.
    const auto at_boundary = [&](const CompressProgress& at, const FireState& f) {
      // Tests: FIRE iterations count as the steps of request_stop_after_steps and
      // simulate_crash_after_steps.
      if (const long long a = g_stop_after.load(); a >= 0) {
        if (a == 0) g_stop.store(true);
        g_stop_after.store(a - 1);
      }
      if (const long long c = g_crash_after.load(); c >= 0) {
        g_crash_after.store(c - 1);
        if (c == 0)
          throw SimulatedCrash("simulated crash inside the compression at phi = " + std::to_string(at.phi));
      }
      const bool stop = g_stop.load();
      const double every = rn.cfg_.output.checkpoint_interval;
      if (!stop && !(every > 0 && wall_now() - rn.last_ckpt_wall_ > every)) return;
      rn.prepare_checkpoint(at, f, trials_per_rod);
      if (stop)
        throw Interrupted(
            "interrupted inside the prepare stage (compression at phi = " + std::to_string(at.phi) +
            "); checkpoint written. Continue with: rodpile run --resume " + rn.opt_.out_dir);
    };
    CompressSettings cs;
    cs.phi_target = g.phi0;
    cs.growth = pp.growth;
    cs.step = minimize_params(pp);
    cs.step.max_steps = pp.step_max_steps;
    cs.final_ = minimize_params(pp);
    cs.target_lengths = Vec3{g.lx, g.ly, g.lz};
    int k = 0;
    const CompressReport rep = compress_to(
        *rn.sim_, cs,
        [&](const CompressStepResult& x) {
          if (x.r.stop != MinimizeStop::overlap || ++k % 10 == 0 || x.phi >= g.phi0) {
            char c[240];
            std::snprintf(
                c, sizeof c, "prepare: phi = %.5f  %lld FIRE steps (%s)  largest overlap %.3g d  E = %.3g",
                x.phi, static_cast<long long>(x.r.steps), stop_name(x.r.stop), x.r.max_overlap, x.r.energy);
            rn.log(c);
          }
        },
        progress, from ? &*from : nullptr, at_boundary);
    rn.stage_step_ = rep.fire_steps;
    for (const char* key : kCompressScalars) rn.scalars_.erase(key);
    j["protocol"] = "compress";
    j["phi_start"] = phi_start;
    j["rsa_trials_per_rod"] = trials_per_rod;
    j["compression_steps"] = rep.step_count;
    j["growth"] = pp.growth;
    if (rep.phi_jam > 0) {
      j["phi_jam"] = rep.phi_jam;
      rn.log("prepare: the overlaps could not be removed from phi = " + std::to_string(rep.phi_jam) +
             " on (this protocol's jamming density for this packing)");
    } else {
      j["phi_jam"] = nullptr;
    }
    return rep.final_;
  }

  /// inflate: uniform random placement at phi0, rods grown from grow_start d, then FIRE at d.
  /// pour: N rods by random sequential addition inside the tube, up to the height where they fill
  /// it at phi0 (rsa_in_cylinder); nothing to minimise (no overlaps).
  static MinimizeResult prepare_pour(Runner& rn, json& j) {
    const RunConfig& c = rn.cfg_;
    const RodShape shape = RodShape::uniform(c.system.diameter, c.system.length, c.system.mass);
    const double R = 0.5 * c.tube.diameter, n = static_cast<double>(*c.system.rods);
    const double height = n * shape.volume() / (*c.system.phi0 * std::numbers::pi * R * R);
    std::int64_t trials = 0;
    State st = rsa_in_cylinder(*c.system.rods, R, height, shape, c.run.seed, 1000000, &trials);
    st.box.periodic = {false, false, false};  // every rod lies inside the tube: nothing to wrap
    rn.log("pour: " + std::to_string(st.size()) +
           " rods placed inside the tube (D = " + std::to_string(c.tube.diameter) +
           ") up to z = " + std::to_string(height) + " at phi0 = " + std::to_string(*c.system.phi0));
    rn.scalars_["phi0"] = *c.system.phi0;
    rn.scalars_["tube_cx"] = c.tube.diameter;
    rn.scalars_["tube_cy"] = c.tube.diameter;
    rn.sim_ = std::make_shared<Simulation>(std::move(st), rn.force_field("prepare"), rn.engine_options());
    j["protocol"] = "pour";
    j["pour_height"] = height;
    j["rsa_trials_per_rod"] = static_cast<double>(trials) / std::max(1.0, n);
    MinimizeResult r;
    r.converged = true;
    r.stop = MinimizeStop::overlap;
    return r;
  }

  static MinimizeResult prepare_inflate(Runner& rn,
                                        const std::function<void(const MinimizeResult&)>& progress, json& j) {
    const PrepareSection& m = rn.cfg_.prepare;
    rn.sim_ =
        std::make_shared<Simulation>(rn.initial_state(), rn.force_field("prepare"), rn.engine_options());
    std::int64_t grow_steps = 0;
    json stages = json::array();
    if (m.grow_stages > 0) {
      // Thin rods untangle the deep crossings of a random placement, then grow to d.
      const double d = rn.sim_->state().shape.diameter;
      MinimizeParams gp = minimize_params(m);
      gp.max_steps = std::max<std::int64_t>(1000, m.max_steps / (4 * m.grow_stages));
      for (std::int64_t k = 0; k < m.grow_stages; ++k) {
        const double frac =
            m.grow_start * std::pow(1.0 / m.grow_start, static_cast<double>(k) / m.grow_stages);
        rn.sim_->mutable_state().shape.diameter = frac * d;
        rn.sim_->invalidate();
        gp.max_overlap = 1e-2 * frac * d;
        gp.force_tol = 1e-4;
        const MinimizeResult g = rn.sim_->minimize(gp, progress);
        grow_steps += g.steps;
        stages.push_back(json{{"diameter", frac * d},
                              {"steps", g.steps},
                              {"stop", stop_name(g.stop)},
                              {"max_overlap", g.max_overlap},
                              {"energy", g.energy}});
        char b[200];
        std::snprintf(b, sizeof b,
                      "prepare: inflated to d = %.4f in %lld FIRE steps (%s), largest overlap %.3g, E = %.3g",
                      frac * d, static_cast<long long>(g.steps), stop_name(g.stop), g.max_overlap, g.energy);
        rn.log(b);
      }
      rn.sim_->mutable_state().shape.diameter = d;
      rn.sim_->invalidate();
    }
    MinimizeResult r = rn.sim_->minimize(minimize_params(m), progress);
    rn.stage_step_ = r.steps + grow_steps;
    j["protocol"] = "inflate";
    j["inflation"] = stages;
    return r;
  }
};

/// prepare: a packing at phi0 by prepare.protocol (unless a state is given: then FIRE only).
/// The compression resumes mid-way from its own checkpoints; the other protocols restart.
class PrepareStage : public FireStage {
 public:
  json run(Runner& rn) const override { return prepare_or_minimize(rn, rn.cfg_.prepare, true); }
};

/// minimize: FIRE only, from the state the run holds.
class MinimizeStage : public FireStage {
 public:
  json run(Runner& rn) const override { return prepare_or_minimize(rn, rn.cfg_.minimize, false); }
};

/// settle: friction, gravity and the floor on; to rest, the creep plateau or t_max.
class SettleStage : public Stage {
 public:
  double t_max(const RunConfig& c) const override { return c.settle.t_max; }
  json run(Runner& rn) const override {
    rn.ensure_sim("settle");
    if (rn.stage_step_ == 0) {
      // Friction, gravity and the floor on, directly below the lowest rod; z open above.
      State& st = rn.sim_->mutable_state();
      st.box.periodic[2] = false;
      if (rn.cfg_.tube.diameter > 0.0 && rn.scalars_.count("tube_cx")) {
        rn.scalars_["tube_rods_removed"] = 0;  // poured into the tube already (its box is open)
      } else if (rn.cfg_.tube.diameter > 0.0) {
        // The tube: a cylinder carved out of the packing on the box's centre line (rods crossing
        // its wall or the box's top and bottom go); x and y open.
        const Vec3 c = 0.5 * (st.box.lo + st.box.hi);
        const std::size_t before = st.size();
        const double h = rn.cfg_.tube.height;
        st = carve_cylinder(st, c.x, c.y, 0.5 * rn.cfg_.tube.diameter, st.box.lo.z,
                            h > 0.0 ? st.box.lo.z + h : st.box.hi.z);
        st.box.periodic[0] = st.box.periodic[1] = false;
        for (auto& im : st.image) im = {0, 0, 0};
        rn.scalars_["tube_cx"] = c.x;
        rn.scalars_["tube_cy"] = c.y;
        rn.scalars_["tube_rods_removed"] = static_cast<double>(before - st.size());
        rn.log("tube: kept " + std::to_string(st.size()) + " of " + std::to_string(before) +
               " rods inside the cylinder of diameter " + std::to_string(rn.cfg_.tube.diameter) +
               (h > 0.0 ? " and height " + std::to_string(h) : std::string()));
        if (st.size() == 0) throw InputError("tube.diameter: no rod lies wholly inside the tube");
      }
      rn.sim_->invalidate();
      rn.scalars_["floor_z"] = lowest_surface_z(st);
      if (!rn.scalars_.count("phi0"))
        rn.scalars_["phi0"] = static_cast<double>(st.size()) * st.shape.volume() / st.box.volume();
    }
    rn.sim_->set_force_field(rn.force_field("settle"));
    const Runner::RestState rs = rn.advance("settle", {rn.cfg_.settle.t_max, true, rn.cfg_.settle.rest, {}});
    const State& st = rn.sim_->state();
    const auto pf = analysis::packing_fraction(st, rn.scalars_["floor_z"]);
    double floor_fz = 0;
    for (const ContactRecord& c : rn.sim_->contacts())
      if (is_floor_contact(c)) floor_fz += c.fn.z;
    const double weight = static_cast<double>(st.size()) * st.shape.mass * rn.cfg_.gravity.g;
    json j = rn.rest_json(rs);
    j["floor_z"] = rn.scalars_["floor_z"];
    j["h_max"] = pf.h_max;
    j["phi0"] = rn.scalars_["phi0"];
    j["phi_settled"] = pf.phi;
    j["phi_bulk"] = pf.phi_bulk;
    j["compaction"] = analysis::compaction(rn.scalars_["phi0"], pf.phi);
    j["compaction_bulk"] = analysis::compaction(rn.scalars_["phi0"], pf.phi_bulk);
    j["floor_force_over_weight"] = weight > 0 ? floor_fz / weight : 0.0;
    if (rn.cfg_.tube.diameter > 0.0) {
      // The packing fraction in the tube, N v_p / (pi R^2 h_max) (phi_settled uses the box's area).
      const double R = 0.5 * rn.cfg_.tube.diameter;
      j["phi_tube"] = pf.h_max > 0 ? static_cast<double>(st.size()) * st.shape.volume() /
                                         (std::numbers::pi * R * R * pf.h_max)
                                   : 0.0;
      j["tube_rods"] = st.size();
      j["tube_axis"] = {rn.scalars_["tube_cx"], rn.scalars_["tube_cy"]};
      j["tube_radius"] = R;
      j["tube_rods_removed"] = rn.scalars_["tube_rods_removed"];
    }
    return j;
  }
};

/// collapse: the y walls go (y opens); N_out(t) and f(t) into collapse_nout.csv.
class CollapseStage : public Stage {
 public:
  double t_max(const RunConfig& c) const override { return c.collapse.t_max; }
  json run(Runner& rn) const override {
    rn.ensure_sim("collapse");
    if (rn.stage_step_ == 0) {
      const State& st = rn.sim_->state();
      if (!rn.scalars_.count("floor_z")) rn.scalars_["floor_z"] = lowest_surface_z(st);
      rn.scalars_["y_lo"] = st.box.lo.y;
      rn.scalars_["y_hi"] = st.box.hi.y;
      rn.sim_->open_axis(1);  // the walls go: two free surfaces with normals +-y
      write_file_atomic(in_dir(rn.opt_.out_dir, rundir::kNout), std::string_view(kNoutHeader));
    }
    rn.sim_->set_force_field(rn.force_field("collapse"));
    const double t0 = rn.sim_->state().time - rn.stage_step_ * rn.cfg_.integration.dt;
    // N_out against the box's y range before the walls went: recorded, tested for f settled, reported.
    auto outside = [&] {
      return analysis::count_outside(rn.sim_->state(), rn.scalars_["y_lo"], rn.scalars_["y_hi"]);
    };
    auto record = [&]() {
      const State& st = rn.sim_->state();
      const auto c = outside();
      std::ostringstream f;
      f << st.step << "," << st.time << "," << st.time - t0 << "," << c.n_out << "," << c.f << "\n";
      append_file(in_dir(rn.opt_.out_dir, rundir::kNout), f.str());
    };
    StagePlan plan{rn.cfg_.collapse.t_max,
                   rn.cfg_.collapse.until_rest,
                   rn.cfg_.collapse.rest,
                   {{"collapse.nout_interval", rn.cfg_.collapse.nout_interval, false, record}}};
    plan.level = [&] { return outside().f; };
    plan.level_window = rn.cfg_.collapse.f_window;
    plan.level_change = rn.cfg_.collapse.f_change;
    const Runner::RestState rs = rn.advance("collapse", plan);
    const State& st = rn.sim_->state();
    const auto c = outside();
    std::vector<double> ys;
    for (std::size_t i = 0; i < st.size(); ++i) ys.push_back(st.pos[i].y);
    std::sort(ys.begin(), ys.end());
    auto pct = [&](double p) { return ys.empty() ? 0.0 : ys[static_cast<std::size_t>(p * (ys.size() - 1))]; };
    json j = rn.rest_json(rs);
    j["n_out"] = c.n_out;
    j["f"] = c.f;
    j["y_p01"] = pct(0.01);
    j["y_p99"] = pct(0.99);
    j["runout"] = 0.5 * ((pct(0.99) - pct(0.01)) - (rn.scalars_["y_hi"] - rn.scalars_["y_lo"]));
    return j;
  }
};

/// lift: the tube rises at tube.lift_speed until its rim clears the pile's top (or is removed at
/// once); N_out(t), the rods whose centre lies outside the tube's radius, into lift_nout.csv; the
/// stage ends at rest (only after the rim has cleared the pile) or at t_max.
class LiftStage : public Stage {
  /// The highest point of any rod surface [d].
  static double pile_top(const State& st) {
    double top = -Wall::kUnbounded;
    for (std::size_t i = 0; i < st.size(); ++i)
      top = std::max(top, st.pos[i].z + st.shape.half_length() * std::fabs(st.axis(i).z) + st.shape.radius());
    return top;
  }

 public:
  double t_max(const RunConfig& c) const override { return c.lift.t_max; }
  json run(Runner& rn) const override {
    rn.ensure_sim("lift");
    if (!rn.scalars_.count("tube_cx"))
      throw InputError("lift: no tube to lift (the settle stage carves it; run.stages needs settle first)");
    const double R = 0.5 * rn.cfg_.tube.diameter, cx = rn.scalars_["tube_cx"], cy = rn.scalars_["tube_cy"];
    const double floor_z = rn.scalars_["floor_z"];
    if (rn.stage_step_ == 0) {
      // How long the rim takes to clear the pile's top (1 d above the highest cap).
      const double top = std::max(floor_z, pile_top(rn.sim_->state()));
      rn.scalars_["lift_top"] = top - floor_z;
      rn.scalars_["lift_clear"] =
          rn.cfg_.tube.lift_speed > 0.0 ? (top + 1.0 - floor_z) / rn.cfg_.tube.lift_speed : 0.0;
      write_file_atomic(in_dir(rn.opt_.out_dir, rundir::kLiftNout), std::string_view(kNoutHeader));
    }
    rn.sim_->set_force_field(rn.force_field("lift"));
    const double t0 = rn.sim_->state().time - rn.stage_step_ * rn.cfg_.integration.dt;
    auto record = [&]() {
      const State& st = rn.sim_->state();
      const auto c = analysis::count_outside_tube(st, cx, cy, R);
      std::ostringstream f;
      f << st.step << "," << st.time << "," << st.time - t0 << "," << c.n_out << "," << c.f << "\n";
      append_file(in_dir(rn.opt_.out_dir, rundir::kLiftNout), f.str());
    };
    const Runner::RestState rs =
        rn.advance("lift", {rn.cfg_.lift.t_max,
                            rn.cfg_.lift.until_rest,
                            rn.cfg_.lift.rest,
                            {{"lift.nout_interval", rn.cfg_.lift.nout_interval, false, record}},
                            rn.scalars_["lift_clear"]});
    const State& st = rn.sim_->state();
    std::vector<double> rr;
    for (std::size_t i = 0; i < st.size(); ++i) rr.push_back(std::hypot(st.pos[i].x - cx, st.pos[i].y - cy));
    std::sort(rr.begin(), rr.end());
    const auto out = analysis::count_outside_tube(st, cx, cy, R);
    json j = rn.rest_json(rs);
    j["n_out"] = out.n_out;
    j["f"] = out.f;
    j["collapsed"] = out.f > rn.cfg_.tube.collapse_f;
    j["pile_height"] = rn.scalars_["lift_top"];  // before the lift [d]
    j["final_height"] = pile_top(st) - floor_z;  // after it [d]
    j["lift_clear_time"] = rn.scalars_["lift_clear"];
    j["r_p99"] = rr.empty() ? 0.0 : rr[static_cast<std::size_t>(0.99 * static_cast<double>(rr.size() - 1))];
    j["runout"] = j["r_p99"].get<double>() - R;
    return j;
  }
};

/// dynamics: plain time integration under the run's force field.
class DynamicsStage : public Stage {
 public:
  double t_max(const RunConfig& c) const override { return c.dynamics.t_max; }
  json run(Runner& rn) const override {
    rn.ensure_sim("dynamics");
    if (rn.stage_step_ == 0 && rn.cfg_.floor.enabled && !rn.scalars_.count("floor_z"))
      rn.scalars_["floor_z"] = lowest_surface_z(rn.sim_->state());
    rn.sim_->set_force_field(rn.force_field("dynamics"));
    return rn.rest_json(rn.advance(
        "dynamics", {rn.cfg_.dynamics.t_max, rn.cfg_.dynamics.until_rest, rn.cfg_.dynamics.rest, {}}));
  }
};

const Stage& stage_named(const std::string& name) {
  static const PrepareStage prepare;
  static const MinimizeStage minimize;
  static const SettleStage settle;
  static const CollapseStage collapse;
  static const DynamicsStage dynamics;
  static const LiftStage lift;
  static const std::map<std::string, const Stage*> table{{"prepare", &prepare},   {"minimize", &minimize},
                                                         {"settle", &settle},     {"collapse", &collapse},
                                                         {"dynamics", &dynamics}, {"lift", &lift}};
  const auto it = table.find(name);
  if (it == table.end()) throw std::logic_error("no stage named '" + name + "'");
  return *it->second;
}

std::vector<std::string> stage_names() {
  std::vector<std::string> v;
  for (const std::string& n : allowed_stages()) {
    (void)stage_named(n);  // throws for a name the table lacks
    v.push_back(n);
  }
  return v;
}

void install_signal_handlers() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}

void simulate_crash_after_steps(long long steps) { g_crash_after.store(steps); }

void request_stop_after_steps(long long steps) {
  g_stop_after.store(steps);
  if (steps < 0) g_stop.store(false);
}

namespace {

std::unique_ptr<Runner> make_fresh(const RunConfig& cfg, const RunOptions& opt) {
  auto r = std::make_unique<Runner>(cfg, opt);
  r->setup_fresh();
  return r;
}

std::unique_ptr<Runner> make_branch(const std::string& from, const std::vector<std::string>& overrides,
                                    const RunOptions& opt, bool zero_velocities) {
  const fs::path src = fs::is_directory(from) ? fs::path(from) / "checkpoint.bin" : fs::path(from);
  CheckpointData c = read_checkpoint(src.string());
  const RunConfig cfg =
      parse_config_string(c.config_toml, "the checkpoint's config (" + src.string() + ")", overrides);
  // The parent's finished stages, when its summary.json lies beside the checkpoint.
  json parent = json::array();
  const fs::path sj = src.parent_path() / "summary.json";
  if (fs::exists(sj)) {
    std::ifstream in(sj);
    const json s = json::parse(in, nullptr, false);
    if (s.is_object() && s.contains("stages"))
      for (const json& x : s["stages"])
        if (x.value("status", "") == "done" && x.value("end_time", 1e300) <= c.state.time)
          parent.push_back(x);
  }
  json info{{"from", src.string()}, {"set", overrides}};
  auto r = std::make_unique<Runner>(cfg, opt);
  r->setup_branch(std::move(c), parent, info, zero_velocities);
  return r;
}

std::unique_ptr<Runner> make_resume(const std::string& dir, RunOptions opt) {
  opt.out_dir = dir;
  const auto redo = [&dir] {
    return "start it again with `rodpile run " + dir + "/config.toml --out " + dir + " --overwrite`";
  };
  if (dir.empty()) throw InputError("--resume needs a run directory, not ''");
  if (!fs::exists(dir)) throw InputError("cannot resume: run directory " + dir + " does not exist");
  if (!fs::is_directory(dir))
    throw InputError("cannot resume: " + dir + " is not a directory (--resume takes the run directory)");
  // The lock first: the checkpoint read below must not be overtaken by a writer that holds it.
  std::unique_ptr<DirLock> lock = lock_run_dir(dir, opt.break_lock);
  const std::string ckpt = in_dir(dir, rundir::kCheckpoint);
  if (!fs::exists(ckpt)) {
    if (!fs::exists(in_dir(dir, rundir::kConfig)))
      throw InputError("cannot resume: " + dir + " holds no run (no config.toml, no checkpoint.bin)");
    throw InputError("cannot resume: " + dir +
                     " holds no checkpoint: the run stopped before its first one (written when the first "
                     "stage, usually prepare, ends, or inside prepare's compression every "
                     "output.checkpoint_interval and on SIGINT/SIGTERM), so there is nothing to continue; " +
                     redo());
  }
  if (!fs::is_regular_file(ckpt)) throw InputError("cannot resume: " + ckpt + " is not a regular file");
  const CheckpointData c = read_checkpoint(ckpt);
  const RunConfig was = parse_config_string(c.config_toml, "the checkpoint's config (" + ckpt + ")");
  if (c.stage_index >= static_cast<int>(was.run.stages.size()))
    throw AlreadyFinished("the run in " + dir + " is finished (all " + std::to_string(was.run.stages.size()) +
                          " stages done): nothing to resume. To go on from its end, branch it: rodpile run "
                          "--branch " +
                          dir + " --out NEW_DIR --set 'run.stages=[...]'");
  if (!fs::exists(in_dir(dir, rundir::kConfig)))
    throw InputError("cannot resume: " + dir + "/config.toml is missing (the run's resolved config)");
  const RunConfig cfg = parse_config_file(in_dir(dir, rundir::kConfig));
  // An edited config.toml: only what does not change the physics already run may change.
  std::vector<std::string> refused;
  std::string diff;
  const auto& stages = was.run.stages;
  for (const ConfigChange& ch : config_diff(was, cfg)) {
    const std::string sec = ch.key.substr(0, ch.key.find('.'));
    const std::string key = ch.key.substr(ch.key.find('.') + 1);
    bool ok = sec == "output" || ch.key == "run.threads";
    if (!ok && (key == "t_max" || key == "until_rest")) {
      ok = true;  // the section's stages must all be current or still to come
      bool used = false;
      for (int k = 0; k < static_cast<int>(stages.size()); ++k)
        if (stages[k] == sec) {
          used = true;
          if (k < c.stage_index) ok = false;
        }
      ok = ok && used;
    }
    diff += "\n  " + ch.key + ": " + ch.before + " -> " + ch.after + (ok ? "" : "   (not allowed)");
    if (!ok) refused.push_back(ch.key);
  }
  if (!refused.empty())
    throw InputError("cannot resume " + dir + ": its config.toml was edited since the checkpoint, and " +
                     std::to_string(refused.size()) +
                     " of the changes would alter what was already run:" + diff +
                     "\nA resumed run may change only output.*, run.threads, and t_max / until_rest of the "
                     "current and later stages. Undo the others, or branch the run instead: rodpile run "
                     "--branch " +
                     dir + " --out NEW_DIR --set key=value");
  auto r = std::make_unique<Runner>(cfg, opt);
  if (!diff.empty()) std::fprintf(stderr, "resuming with the edited config.toml:%s\n", diff.c_str());
  r->setup_resume(c, std::move(lock));
  return r;
}

}  // namespace

json run_job(const RunConfig& cfg, const RunOptions& opt) {
  g_stop.store(false);
  return make_fresh(cfg, opt)->loop();
}

json branch_job(const std::string& from, const std::vector<std::string>& overrides, const RunOptions& opt,
                bool zero_velocities) {
  g_stop.store(false);
  return make_branch(from, overrides, opt, zero_velocities)->loop();
}

json resume_job(const std::string& dir, RunOptions opt) {
  g_stop.store(false);
  return make_resume(dir, std::move(opt))->loop();
}

Job::Job(std::unique_ptr<Runner> r) : r_(std::move(r)) {}
Job::~Job() = default;

std::unique_ptr<Job> Job::fresh(const RunConfig& cfg, const RunOptions& opt) {
  return std::unique_ptr<Job>(new Job(make_fresh(cfg, opt)));
}
std::unique_ptr<Job> Job::resume(const std::string& dir, RunOptions opt) {
  return std::unique_ptr<Job>(new Job(make_resume(dir, std::move(opt))));
}
std::unique_ptr<Job> Job::branch(const std::string& from, const std::vector<std::string>& overrides,
                                 const RunOptions& opt, bool zero_velocities) {
  return std::unique_ptr<Job>(new Job(make_branch(from, overrides, opt, zero_velocities)));
}

json Job::run(std::int64_t max_steps, const std::string& until_stage) {
  if (!until_stage.empty()) {
    const auto& st = r_->config().run.stages;
    bool ahead = false;
    for (std::size_t k = static_cast<std::size_t>(std::max(0, r_->stage_index())); k < st.size(); ++k)
      ahead = ahead || st[k] == until_stage;
    if (!ahead) {
      std::string left;
      for (std::size_t k = static_cast<std::size_t>(std::max(0, r_->stage_index())); k < st.size(); ++k)
        left += (left.empty() ? "" : ", ") + st[k];
      throw InputError("stage = \"" + until_stage + "\": not among the stages still to run (" +
                       (left.empty() ? std::string("none: the run is finished") : left) + ")");
    }
  }
  r_->check_usable();
  if (max_steps == 0 || r_->finished()) return r_->summary();
  g_stop.store(false);
  return r_->loop(max_steps < 0 ? -1 : max_steps, until_stage);
}
bool Job::finished() const { return r_->finished(); }
const json& Job::summary() const { return r_->summary(); }
std::string Job::stage() const {
  return r_->finished() ? std::string()
                        : r_->config().run.stages.at(static_cast<std::size_t>(r_->stage_index()));
}
int Job::stage_index() const { return r_->stage_index(); }
std::int64_t Job::stage_step() const { return r_->stage_step(); }
std::shared_ptr<Simulation> Job::simulation() const { return r_->simulation(); }
const RunConfig& Job::config() const { return r_->config(); }
const std::string& Job::out_dir() const { return r_->options().out_dir; }
void Job::set_progress(ProgressCallback cb) { r_->set_progress(std::move(cb)); }

}  // namespace rodpile
