// `rodpile analyze` as library calls (analysis/report.hpp); docs/analysis.md describes every file.
#include "analysis/report.hpp"

#include <omp.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <regex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "analysis/common.hpp"
#include "analysis/frame_analysis.hpp"
#include "analysis/movie.hpp"
#include "analysis/png.hpp"
#include "analysis/render.hpp"
#include "analysis/run_analysis.hpp"
#include "config/config.hpp"
#include "config/law.hpp"
#include "engine/simulation.hpp"
#include "io/atomic_file.hpp"
#include "io/contacts_dump.hpp"
#include "io/dump.hpp"
#include "run/run_dir.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace rodpile::analysis {

namespace {

using Options = AnalyzeOptions;

/// "frame k of n" on stderr: one rewritten line on a terminal, a line per ~10% otherwise.
class Progress {
 public:
  explicit Progress(const std::string& mode) {
    mode_ = mode == "auto" ? (isatty(fileno(stderr)) ? "tty" : "plain") : mode;
  }
  void frame(const std::string& what, std::size_t k, std::size_t n, const std::string& extra = "") const {
    if (mode_ == "off") return;
    char b[256];
    std::snprintf(b, sizeof b, "[analyze] %s: frame %zu of %zu%s%s", what.c_str(), k, n,
                  extra.empty() ? "" : "  ", extra.c_str());
    if (mode_ == "tty") {
      std::fprintf(stderr, "\r%-100s", b);
      if (k == n) std::fprintf(stderr, "\n");
      std::fflush(stderr);
      return;
    }
    const std::size_t every = std::max<std::size_t>(1, n / 10);
    if (k == 1 || k == n || k % every == 0) std::fprintf(stderr, "%s\n", b);
  }
  void note(const std::string& m) const {
    if (mode_ != "off") std::fprintf(stderr, "[analyze] %s\n", m.c_str());
  }

 private:
  std::string mode_;
};

constexpr const char* kPython = "/usr/bin/python3";

std::string quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

std::string read_text(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

json read_json_file(const fs::path& p) {
  std::ifstream f(p);
  if (!f) return json::object();
  try {
    return json::parse(f);
  } catch (const std::exception& e) {
    throw std::runtime_error(p.string() + ": not valid JSON (" + e.what() + ")");
  }
}

void write_json_file(const fs::path& p, const json& j) {
  io::write_text_atomic(p.string(), [&](std::ostream& f) { f << j.dump(2) << '\n'; });
}

double nan_value() { return std::numeric_limits<double>::quiet_NaN(); }

// ---------------------------------------------------------------------------------------------
// Locating the plot scripts

/// scripts/plots: $RODPILE_SCRIPTS, else next to the executable (exe/../scripts/plots for an
/// install, exe/../../scripts/plots for a build dir inside the tree), else the source dir that
/// the build dir's CMakeCache.txt names.
fs::path find_scripts_dir() {
  auto ok = [](const fs::path& d) { return fs::is_regular_file(d / "plotlib.py"); };
  if (const char* env = std::getenv("RODPILE_SCRIPTS"); env && *env) {
    if (ok(env)) return env;
    throw std::runtime_error(std::string("RODPILE_SCRIPTS=") + env + " holds no plotlib.py");
  }
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path dir = exe.parent_path();
    for (const fs::path& c : {dir / "scripts/plots", dir.parent_path() / "scripts/plots"})
      if (ok(c)) return fs::weakly_canonical(c);
    std::ifstream cache(dir / "CMakeCache.txt");
    std::string line;
    while (std::getline(cache, line)) {
      const std::string key = "CMAKE_HOME_DIRECTORY:INTERNAL=";
      if (line.rfind(key, 0) == 0) {
        const fs::path c = fs::path(line.substr(key.size())) / "scripts/plots";
        if (ok(c)) return c;
      }
    }
  }
  return {};
}

// ---------------------------------------------------------------------------------------------
// Contacts

/// Contacts of a state evaluated by the engine from scratch: normal forces exact, tangential
/// springs zero (a state file holds no contact history).
ContactList engine_contacts(const State& st, const RunConfig& cfg, double z0) {
  ForceField ff;
  const auto& c = cfg.contact;
  const auto& w = cfg.floor;
  ff.pair = law_params(c);
  ff.floor = law_params(w);
  ff.floor_enabled = cfg.floor.enabled && std::isfinite(z0) && !st.box.periodic[2];
  ff.floor_z = ff.floor_enabled ? z0 : 0.0;
  const auto& d = cfg.gravity.direction;
  ff.gravity = cfg.gravity.g * Vec3{d[0], d[1], d[2]};
  EngineOptions eo;
  eo.dt = cfg.integration.dt;
  eo.skin = cfg.integration.skin;
  eo.allow_large_dt = true;  // nothing is integrated
  eo.check_overlap = false;
  Simulation sim(st, ff, eo);
  return sim.contacts();
}

struct ContactsFor {
  ContactList list;
  std::string source;  ///< "contact dump FILE", "engine (...)", ...
  bool springs_zero = false;
};

/// The contacts of `st`: from `cdump` when it exists and belongs to the same step and boundary
/// conditions, else recomputed by the engine. A dump written after the y walls were opened at
/// the same step (the runner writes the first collapse frame under the settled step) lacks the
/// contacts through the periodic y boundary: those are added from the engine (springs zero).
ContactsFor contacts_for(const State& st, const fs::path& cdump, const RunConfig& cfg, double z0);

/// The same from a contact dump frame already read (`name` for the source line).
ContactsFor contacts_from_frame(const State& st, io::ContactFrame cf, const std::string& name,
                                const RunConfig& cfg, double z0) {
  ContactsFor r;
  if (cf.box.periodic == st.box.periodic) {
    r.list = std::move(cf.contacts);
    r.source = "contact dump " + name;
    return r;
  }
  std::set<std::pair<std::int64_t, std::int64_t>> have;
  for (const auto& c : cf.contacts) have.insert({std::min(c.id_i, c.id_j), std::max(c.id_i, c.id_j)});
  std::size_t added = 0;
  for (const auto& c : engine_contacts(st, cfg, z0)) {
    if (c.id_j < 0) continue;  // floor contacts are unaffected by the y boundary
    if (have.count({std::min(c.id_i, c.id_j), std::max(c.id_i, c.id_j)})) continue;
    cf.contacts.push_back(c);
    ++added;
  }
  r.list = std::move(cf.contacts);
  r.source = "contact dump " + name + " (written after the y walls opened) + " + std::to_string(added) +
             " contacts through the periodic y boundary recomputed by the engine " +
             "(their tangential springs are zero)";
  r.springs_zero = added > 0;
  return r;
}

ContactsFor contacts_for(const State& st, const fs::path& cdump, const RunConfig& cfg, double z0) {
  if (!cdump.empty() && fs::exists(cdump)) {
    io::ContactFrame cf = io::read_contacts_dump(cdump.string());
    if (cf.step == st.step) return contacts_from_frame(st, std::move(cf), cdump.filename().string(), cfg, z0);
  }
  ContactsFor r;
  r.list = engine_contacts(st, cfg, z0);
  r.source =
      "recomputed by the engine from the state (tangential springs are zero, so f_t = 0 apart from damping)";
  r.springs_zero = true;
  return r;
}

/// The contact dump written with a stage dump (X.dump -> X.contacts.dump), read, when it exists and
/// holds the same step and boundary conditions as `st`; with the file's name.
std::optional<std::pair<io::ContactFrame, std::string>> stage_contacts_for(const fs::path& state_file,
                                                                           const State& st) {
  std::string name = state_file.filename().string();
  if (name.size() < 5 || name.compare(name.size() - 5, 5, ".dump") != 0 || name.rfind("frame.", 0) == 0)
    return std::nullopt;
  const fs::path c = state_file.parent_path() / (name.substr(0, name.size() - 5) + ".contacts.dump");
  if (!fs::exists(c)) return std::nullopt;
  io::ContactFrame cf = io::read_contacts_dump(c.string());
  if (cf.step != st.step || cf.box.periodic != st.box.periodic) return std::nullopt;
  return std::make_pair(std::move(cf), c.filename().string());
}

// ---------------------------------------------------------------------------------------------
// Run directories

using TrajFrame = rundir::Frame;

/// traj/frame.<step>.dump[.gz] with their contact dumps, in step order.
std::vector<TrajFrame> list_traj(const fs::path& run) { return rundir::list_frames(run); }

fs::path existing(const fs::path& base) {
  if (fs::exists(base)) return base;
  fs::path gz = base;
  gz += ".gz";
  return fs::exists(gz) ? gz : fs::path{};
}

bool is_run_dir(const fs::path& p) {
  return fs::is_directory(p) && (fs::exists(p / "summary.json") || fs::exists(p / "config.toml")) &&
         (fs::exists(p / "settle.dump") || fs::exists(p / "final.dump") || fs::is_directory(p / "traj"));
}

void require_run_dir(const fs::path& p) {
  if (!fs::exists(p)) throw std::invalid_argument("analyze: " + p.string() + ": no such file or directory");
  if (!is_run_dir(p))
    throw std::invalid_argument("analyze: " + p.string() +
                                " is not a run directory (expected config.toml or summary.json together with "
                                "settle.dump, final.dump or traj/, as written by `rodpile run`)");
}

/// The one lookup rule of run/run_dir.hpp: the last finished stage of that name.
const json* stage_result(const json& summary, const std::string& name) {
  return rundir::find_stage(summary, name);
}

double json_number(const json* j, const char* key) {
  if (!j || !j->contains(key) || !(*j)[key].is_number()) return nan_value();
  return (*j)[key].get<double>();
}

/// Everything `analyze` needs to know about one run directory.
struct RunInfo {
  fs::path dir;
  RunConfig cfg;
  json summary;
  AnalysisParams params;
  State settled;
  fs::path settled_file;
  ContactsFor settled_contacts;
  bool has_collapse = false;
  std::vector<TrajFrame> later;   ///< frames after the settled state, in time order
  std::vector<TrajFrame> before;  ///< frames up to the settled state (settling), for the record
};

RunInfo load_run(const fs::path& dir, const Options& o) {
  require_run_dir(dir);
  RunInfo r;
  r.dir = dir;
  r.summary = read_json_file(dir / rundir::kSummary);
  r.cfg = fs::exists(dir / "config.toml") ? parse_config_file((dir / "config.toml").string()) : default_job();
  const json* settle = stage_result(r.summary, "settle");
  r.has_collapse =
      stage_result(r.summary, "collapse") != nullptr ||
      std::find(r.cfg.run.stages.begin(), r.cfg.run.stages.end(), "collapse") != r.cfg.run.stages.end();
  const std::vector<TrajFrame> traj = list_traj(dir);

  // The settled state: settle.dump, else the dump of the stage before the collapse, else the
  // last frame before the collapse started, else the first frame.
  fs::path src = existing(dir / "settle.dump");
  if (src.empty()) {
    const auto& st = r.cfg.run.stages;
    const auto it = std::find(st.begin(), st.end(), "collapse");
    if (it != st.begin() && it != st.end()) src = existing(dir / (*(it - 1) + ".dump"));
  }
  if (src.empty() && !traj.empty()) {
    src = traj.front().dump;
    const json* col = stage_result(r.summary, "collapse");
    const json* prev = nullptr;
    if (col && r.summary.contains("stages"))
      for (const auto& s : r.summary["stages"]) {
        if (&s == col) break;
        prev = &s;
      }
    const double t_start = json_number(prev, "end_time");
    if (std::isfinite(t_start))
      for (const auto& f : traj)
        if (io::read_dump(f.dump.string()).time <= t_start + 1e-9) src = f.dump;
  }
  if (src.empty()) src = existing(dir / "final.dump");
  if (src.empty())
    throw std::invalid_argument("analyze: " + dir.string() + " holds no state file to analyse");
  r.settled_file = src;
  r.settled = io::read_dump(src.string());

  // Parameters of the run.
  AnalysisParams& p = r.params;
  p.mu = r.cfg.contact.mu;
  p.kt = r.cfg.contact.kt;
  p.slip_threshold = o.slip_threshold;
  p.slip_window = r.cfg.output.slip_window;
  p.g = r.cfg.gravity.g;
  p.z0 = json_number(settle, "floor_z");
  p.phi0 = json_number(settle, "phi0");
  if (std::isnan(p.phi0)) p.phi0 = json_number(stage_result(r.summary, "prepare"), "phi0");
  if (std::isnan(p.phi0) && r.cfg.system.phi0) p.phi0 = *r.cfg.system.phi0;
  if (std::isnan(p.z0)) p.z0 = estimate_floor_z(r.settled);
  p.y_lo = r.settled.box.lo.y;
  p.y_hi = r.settled.box.hi.y;
  if (settle && settle->contains("tube_axis") && (*settle)["tube_axis"].size() == 2) {
    const json& ax = (*settle)["tube_axis"];  // a tube-lift run: outside the tube's radius, not the box's y
    p.tube_cx = ax[0].get<double>();
    p.tube_cy = ax[1].get<double>();
    p.tube_r = json_number(settle, "tube_radius");
  }
  p.strain.cutoff = o.strain_cutoff;
  p.label = fs::weakly_canonical(dir).filename().string();

  // Its contacts: the stage's own contact dump (settle.dump -> settle.contacts.dump, written
  // with the springs before the y walls opened), else the trajectory's dump of the same step.
  if (auto sc = stage_contacts_for(src, r.settled)) {
    r.settled_contacts = contacts_from_frame(r.settled, std::move(sc->first), sc->second, r.cfg, p.z0);
  } else {
    fs::path cdump;
    for (const auto& f : traj)
      if (f.step == r.settled.step) cdump = f.contacts;
    r.settled_contacts = contacts_for(r.settled, cdump, r.cfg, p.z0);
  }

  for (const auto& f : traj) (f.step > r.settled.step ? r.later : r.before).push_back(f);
  const fs::path fin = existing(dir / "final.dump");
  if (!fin.empty()) {
    const State last = io::read_dump(fin.string());
    if (last.step > r.settled.step && (r.later.empty() || r.later.back().step < last.step))
      r.later.push_back(TrajFrame{last.step, fin, {}});
  }
  return r;
}

// ---------------------------------------------------------------------------------------------
// Pictures

struct Outputs {
  json renders = json::array();
  json plots = json::object();
  json movie = json::object();
  std::vector<std::string> failures;
};

void snapshot(const State& st, const std::string& name, const fs::path& dir, int width, Outputs& out) {
  fs::create_directories(dir);
  const std::pair<const char*, RenderOptions> views[] = {{"side", view_side_yz(width)},
                                                         {"oblique", view_oblique(width)}};
  for (const auto& [view, opt] : views) {
    RenderOptions o = opt;
    o.max_height = 3 * width;
    // A spread-out heap is much wider than high: widen the image (up to 3x) so that it keeps
    // at least width/4 pixels of height.
    const auto b = screen_bounds(st, o);
    const double aspect = (b[3] - b[2]) / std::max(1e-9, b[1] - b[0]);
    if (aspect > 0 && aspect < 0.25) o.width = std::min(3 * width, static_cast<int>(0.25 * width / aspect));
    const fs::path p = dir / (name + "_" + view + ".png");
    write_png(p, render(st, o));
    out.renders.push_back(p.string());
  }
}

struct PlotJob {
  std::string name;    ///< output PNG stem, e.g. fig4_fout
  std::string script;  ///< file in scripts/plots
  std::vector<std::string> args;
};

/// Run the figure scripts; each writes plots/<name>.png. A failure is recorded with its stderr.
void run_plots(const std::vector<PlotJob>& jobs, const fs::path& plots_dir, const Progress& prog,
               Outputs& out) {
  if (jobs.empty()) return;
  const fs::path scripts = find_scripts_dir();
  auto fail = [&](const std::string& name, const std::string& why) {
    out.plots[name] = {{"ok", false}, {"error", why}};
    out.failures.push_back(name + ": " + why);
    std::fprintf(stderr, "rodpile analyze: plot %s failed: %s\n", name.c_str(), why.c_str());
  };
  if (scripts.empty()) {
    for (const auto& j : jobs)
      fail(j.name, "scripts/plots not found (set RODPILE_SCRIPTS to the directory holding plotlib.py)");
    return;
  }
  if (!fs::exists(kPython)) {
    for (const auto& j : jobs)
      fail(j.name, std::string(kPython) +
                       " not found (install python3-matplotlib, see scripts/setup.sh, or pass "
                       "--no-plots)");
    return;
  }
  fs::create_directories(plots_dir);
  const std::string python = "env -u PYTHONPATH -u PYTHONHOME MPLBACKEND=Agg " + std::string(kPython) + " ";
  auto record = [&](const PlotJob& j, bool ok, std::string msg, const std::string& status) {
    const fs::path png = plots_dir / (j.name + ".png");
    const bool made = fs::exists(png) && fs::file_size(png) > 0;
    if (!ok || !made) {
      while (!msg.empty() && (msg.back() == '\n' || msg.back() == ' ')) msg.pop_back();
      fail(j.name, (!ok ? status : std::string("no PNG written")) + (msg.empty() ? "" : "\n" + msg));
      return;
    }
    out.plots[j.name] = {{"ok", true}, {"file", png.string()}, {"script", j.script}};
  };
  for (const auto& j : jobs) fs::remove(plots_dir / (j.name + ".png"));

  // All scripts in one interpreter (batch.py imports matplotlib once) ...
  json todo = json::array();
  for (const auto& j : jobs)
    todo.push_back({{"name", j.name},
                    {"script", j.script},
                    {"args", j.args},
                    {"out", (plots_dir / (j.name + ".png")).string()}});
  const fs::path jobs_file = plots_dir / ".batch_jobs.json";
  const fs::path results_file = plots_dir / ".batch_results.json";
  const fs::path batch_err = plots_dir / ".batch.stderr";
  write_json_file(jobs_file, todo);
  fs::remove(results_file);
  json results = json::object();
  if (fs::exists(scripts / "batch.py")) {
    std::string names;
    for (const auto& j : jobs) names += (names.empty() ? "" : ", ") + j.name;
    prog.note("plots: " + names);
    const std::string cmd = python + quote((scripts / "batch.py").string()) + " " +
                            quote(jobs_file.string()) + " " + quote(results_file.string()) +
                            " >/dev/null 2>" + quote(batch_err.string());
    (void)std::system(cmd.c_str());
    if (fs::exists(results_file)) {
      try {
        results = read_json_file(results_file);
      } catch (const std::exception&) {
        results = json::object();
      }
    }
  }
  fs::remove(jobs_file);
  fs::remove(results_file);
  fs::remove(batch_err);
  // ... and, for any job the batch did not report on, one interpreter per script.
  for (const auto& j : jobs) {
    if (results.contains(j.name)) {
      const json& r = results[j.name];
      record(j, r.value("ok", false), r.value("stderr", ""), "the script failed");
      continue;
    }
    const fs::path err = plots_dir / ("." + j.name + ".stderr");
    std::string cmd = python + quote((scripts / j.script).string());
    for (const auto& a : j.args) cmd += " " + quote(a);
    cmd += " -o " + quote((plots_dir / (j.name + ".png")).string()) + " >/dev/null 2>" + quote(err.string());
    prog.note("plot " + j.name + ".png (" + j.script + ")");
    const int rc = std::system(cmd.c_str());
    const std::string msg = read_text(err);
    fs::remove(err);
    record(j, rc == 0, msg, "exit status " + std::to_string(rc));
  }
}

/// The movie of a list of dumps with one fixed camera (side view): pass 1 (done by the caller)
/// collected the screen bounds, this renders and encodes.
void make_movie(const std::vector<fs::path>& dumps, const std::array<double, 4>& window, const fs::path& dir,
                int width, double time_offset, const Progress& prog, Outputs& out) {
  fs::create_directories(dir);
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".png" && e.path().filename().string().rfind("frame_", 0) == 0)
      fs::remove(e.path());
  RenderOptions opt = view_side_yz(width);
  opt.window = window;
  opt.max_height = 3 * width;
  opt.height = render(State{}, opt).height;
  for (std::size_t k = 0; k < dumps.size(); ++k) {
    const State st = io::read_dump(dumps[k].string());
    write_png(frame_path(dir, k), render(st, opt));
    char b[64];
    std::snprintf(b, sizeof b, "t = %.0f", st.time - time_offset);
    prog.frame("movie", k + 1, dumps.size(), b);
  }
  std::string msg;
  const fs::path mp4 = dir / "movie.mp4";
  const int fps = std::clamp(static_cast<int>(dumps.size() / 10), 5, 25);
  const bool ok = encode_movie(dir, mp4, fps, &msg);
  out.movie = {{"frames", dumps.size()}, {"dir", dir.string()}, {"fps", fps}, {"encoded", ok}};
  if (ok)
    out.movie["file"] = mp4.string();
  else {
    out.movie["message"] = msg;
    prog.note("movie: " + msg);
  }
}

// ---------------------------------------------------------------------------------------------
// Reporting

double scalar(const FrameAnalysis& fa, const std::string& key) {
  const auto it = fa.scalars.find(key);
  return it == fa.scalars.end() ? nan_value() : it->second.mean();
}

void print_frame(const char* title, const FrameAnalysis& fa) {
  std::printf(
      "  %-8s t = %-8.0f N = %.0f  h_max = %.1f  phi = %.4f  1-3<cos^2> = %.3f  z = %.2f  f_out = %.3f\n",
      title, fa.time, scalar(fa, "N"), scalar(fa, "h_max"), scalar(fa, "phi"), scalar(fa, "order_parameter"),
      scalar(fa, "z_per_rod"), scalar(fa, "f_out"));
}

int finish_report(const fs::path& out_dir, json analyze_meta, const Outputs& out, const Options& o) {
  analyze_meta["renders"] = out.renders;
  analyze_meta["plots"] = out.plots;
  if (!out.movie.empty()) analyze_meta["movie"] = out.movie;
  json meta = read_json_file(out_dir / "meta.json");
  meta["analyze"] = analyze_meta;
  write_json_file(out_dir / "meta.json", meta);
  std::printf("analysis written to %s\n", out_dir.string().c_str());
  std::size_t n_ok = 0;
  for (const auto& [k, v] : out.plots.items())
    if (v.value("ok", false)) ++n_ok;
  if (!out.plots.empty())
    std::printf("  plots: %zu of %zu in %s\n", n_ok, out.plots.size(), (out_dir / "plots").c_str());
  if (!out.renders.empty())
    std::printf("  snapshots: %zu in %s\n", out.renders.size(), (out_dir / "render").c_str());
  if (out.movie.contains("file")) std::printf("  movie: %s\n", out.movie["file"].get<std::string>().c_str());
  if (out.failures.empty()) return 0;
  std::fprintf(stderr, "rodpile analyze: %zu plot script(s) failed:\n", out.failures.size());
  for (const auto& f : out.failures) std::fprintf(stderr, "  %s\n", f.c_str());
  return o.keep_going ? 0 : 1;
}

// ---------------------------------------------------------------------------------------------
// The three modes

int impl_analyze_run(const fs::path& dir, const Options& o) {
  Progress prog(o.progress);
  RunInfo run = load_run(dir, o);
  const fs::path out_dir = o.out.empty() ? dir / "analysis" : fs::path(o.out);
  // Times are counted from the wall removal when the run has a collapse, as in the paper.
  const double t0 = run.has_collapse ? run.settled.time : 0.0;
  json am;
  am["mode"] = "run";
  am["run_dir"] = fs::weakly_canonical(dir).string();
  am["time_origin"] = t0;
  am["time_note"] = run.has_collapse ? "times are counted from the wall removal (the settled state is t = 0)"
                                     : "times as in the run (no collapse stage)";
  am["settled"] = {{"file", run.settled_file.string()},
                   {"step", run.settled.step},
                   {"time", run.settled.time},
                   {"contacts", run.settled_contacts.source},
                   {"contacts_n", run.settled_contacts.list.size()}};
  if (run.summary.value("status", "") != "done") {
    std::fprintf(stderr,
                 "rodpile analyze: warning: %s is not finished (summary.json status is not \"done\"); "
                 "analysing what is there\n",
                 dir.c_str());
    am["notes"].push_back("the run was not finished when it was analysed");
  }
  prog.note("settled state: " + run.settled_file.string() + " (step " + std::to_string(run.settled.step) +
            "); contacts: " + run.settled_contacts.source);

  // Which later frames get their own directory: the paper's times (Fig. 10: t = 300, Figs. 11
  // and 12: t = 1000), the middle of short runs, and the last frame ("final").
  const std::size_t n_later = run.later.size();
  std::map<std::size_t, std::string> names;  // index into run.later -> frame name
  std::vector<double> times(n_later, nan_value());
  std::string fig10_frame, fig11_red, fig12_frame;
  if (n_later > 0) {
    // Times from the step numbers (the dumps are read once, in the main pass below).
    const double dt = run.cfg.integration.dt;
    for (std::size_t k = 0; k < n_later; ++k)
      times[k] = run.settled.time + static_cast<double>(run.later[k].step - run.settled.step) * dt - t0;
    const double t_end = times.back();
    auto nearest = [&](double t) {
      std::size_t best = 0;
      for (std::size_t k = 1; k < n_later; ++k)
        if (std::abs(times[k] - t) < std::abs(times[best] - t)) best = k;
      return best;
    };
    auto name_of = [&](std::size_t k) -> std::string {
      if (k + 1 == n_later) return "final";
      return names[k] = frame_name_for_time(times[k]);
    };
    names[n_later - 1] = "final";
    fig10_frame = name_of(nearest(std::min(300.0, t_end)));
    const double t_mid = t_end >= 2000 ? 1000.0 : 0.5 * t_end;
    fig11_red = name_of(nearest(t_mid));
    fig12_frame = name_of(nearest(t_end >= 2000 ? 1000.0 : t_mid));
    if (fig11_red == "final") fig11_red = "settled";
  }

  RunAnalyzer ra(out_dir, run.params);
  const std::size_t n_total = 1 + n_later;
  ra.set_reference(run.settled);
  {
    State s0 = run.settled;
    s0.time -= t0;
    ra.add_frame(s0, run.settled_contacts.list, "settled");
    prog.frame("analysis", 1, n_total, "settled");
  }
  json frames_meta = json::object();
  std::vector<fs::path> movie_dumps{run.settled_file};
  RenderOptions side = view_side_yz(o.width);
  std::array<double, 4> window = screen_bounds(run.settled, side);
  const std::size_t stride = std::max<std::size_t>(1, (n_later + 1 + o.movie_frames - 1) / o.movie_frames);
  std::size_t springs_zero = 0;
  State final_state = run.settled;
  for (std::size_t k = 0; k < n_later; ++k) {
    State st = io::read_dump(run.later[k].dump.string());
    const ContactsFor c = contacts_for(st, run.later[k].contacts, run.cfg, run.params.z0);
    if (c.springs_zero) ++springs_zero;
    const auto b = screen_bounds(st, side);
    window = {std::min(window[0], b[0]), std::max(window[1], b[1]), std::min(window[2], b[2]),
              std::max(window[3], b[3])};
    if ((k + 1) % stride == 0 || k + 1 == n_later) movie_dumps.push_back(run.later[k].dump);
    st.time -= t0;
    const auto it = names.find(k);
    const std::string name = it == names.end() ? "" : it->second;
    const FrameAnalysis& fa = ra.add_frame(st, c.list, name);
    if (!name.empty())
      frames_meta[name] = {{"file", run.later[k].dump.string()}, {"time", fa.time}, {"contacts", c.source}};
    char b2[64];
    std::snprintf(b2, sizeof b2, "t = %.0f  f = %.3f", st.time, scalar(fa, "f_out"));
    prog.frame("analysis", k + 2, n_total, b2);
    if (k + 1 == n_later) {
      final_state = std::move(st);
      final_state.time += t0;
    }
  }
  ra.finish();
  frames_meta["settled"] = am["settled"];
  am["frames"] = frames_meta;
  am["frames_analysed"] = n_total;
  if (springs_zero > 0)
    am["notes"].push_back(std::to_string(springs_zero) +
                          " later frame(s) had no contact dump of their step: their contacts were recomputed "
                          "by the engine with zero tangential springs");
  if (run.settled_contacts.springs_zero)
    am["notes"].push_back("settled contacts: " + run.settled_contacts.source);

  Outputs out;
  if (o.render) {
    prog.note("rendering snapshots");
    snapshot(run.settled, "settled", out_dir / "render", o.width, out);
    if (n_later > 0) snapshot(final_state, "final", out_dir / "render", o.width, out);
  }
  if (o.movie && n_later > 0) make_movie(movie_dumps, window, out_dir / "movie", o.width, t0, prog, out);
  if (o.plots) {
    const std::string d = out_dir.string();
    std::vector<PlotJob> jobs;
    if (n_later > 0) jobs.push_back({"fig4_fout", "fig4_fout.py", {d}});
    jobs.push_back({"fig6_orientation", "fig6_orientation.py", {d, "--frame", "settled"}});
    jobs.push_back({"fig7_contacts", "fig7_contacts.py", {d, "--frame", "settled"}});
    jobs.push_back({"fig9_forces", "fig9_forces.py", {d, "--frame", "settled"}});
    if (n_later > 0) {
      jobs.push_back({"fig10_strain", "fig10_strain.py", {d, "--frame", fig10_frame}});
      jobs.push_back({"fig11_com", "fig11_com.py", {d, "--frames", fig11_red, "final"}});
      jobs.push_back({"fig12_sliding", "fig12_sliding.py", {d, "--frame", fig12_frame}});
    } else {
      jobs.push_back({"fig12_sliding", "fig12_sliding.py", {d, "--frame", "settled"}});
    }
    run_plots(jobs, out_dir / "plots", prog, out);
  }
  print_frame("settled", ra.named_frames().at("settled"));
  if (n_later > 0) print_frame("final", ra.named_frames().at("final"));
  return finish_report(out_dir, am, out, o);
}

/// Strip .dump / .dump.gz (and any other extension) from a file name.
std::string state_stem(const fs::path& p) {
  std::string s = p.filename().string();
  for (const char* ext : {".gz", ".dump"})
    if (s.size() > std::strlen(ext) && s.compare(s.size() - std::strlen(ext), std::string::npos, ext) == 0)
      s.resize(s.size() - std::strlen(ext));
  return s;
}

int impl_analyze_state(const fs::path& file, const Options& o) {
  Progress prog(o.progress);
  if (!fs::exists(file))
    throw std::invalid_argument("analyze: " + file.string() + ": no such file or directory");
  State st = io::read_dump(file.string());
  const std::string stem = state_stem(file);
  fs::path out_dir = o.out;
  if (out_dir.empty()) out_dir = file.parent_path() / (stem + ".analysis");

  // The force field: --config, else the config.toml of the run the file belongs to, else defaults.
  json am;
  am["mode"] = "state";
  am["file"] = fs::weakly_canonical(file).string();
  RunConfig cfg = default_job();
  fs::path run_dir;
  for (const fs::path& c : {file.parent_path(), file.parent_path().parent_path()})
    if (fs::exists(c / "config.toml")) {
      run_dir = c;
      break;
    }
  if (!o.config.empty()) {
    cfg = parse_config_file(o.config);
    am["config"] = o.config;
  } else if (!run_dir.empty()) {
    cfg = parse_config_file((run_dir / "config.toml").string());
    am["config"] = (run_dir / "config.toml").string();
  } else {
    am["config"] = "defaults (no --config and no config.toml next to the file)";
  }
  AnalysisParams p;
  p.mu = cfg.contact.mu;
  p.kt = cfg.contact.kt;
  p.slip_threshold = o.slip_threshold;
  p.slip_window = cfg.output.slip_window;
  p.g = cfg.gravity.g;
  p.strain.cutoff = o.strain_cutoff;
  p.label = stem;
  const json summary = run_dir.empty() ? json::object() : read_json_file(run_dir / rundir::kSummary);
  p.z0 = json_number(stage_result(summary, "settle"), "floor_z");
  p.phi0 = json_number(stage_result(summary, "settle"), "phi0");
  if (std::isnan(p.phi0) && cfg.system.phi0) p.phi0 = *cfg.system.phi0;
  am["z0_source"] =
      std::isnan(p.z0) ? "lowest rod surface point of the state" : "summary.json settle.floor_z";
  if (std::isnan(p.z0)) p.z0 = estimate_floor_z(st);
  // The matching contact dump (traj/frame.X.dump -> traj/contacts.X.dump), else the engine.
  const std::string fname = file.filename().string();
  ContactsFor c;
  if (fname.rfind("frame.", 0) == 0)
    c = contacts_for(st, file.parent_path() / ("contacts." + fname.substr(6)), cfg, p.z0);
  else if (auto sc = stage_contacts_for(file, st))
    c = contacts_from_frame(st, std::move(sc->first), sc->second, cfg, p.z0);
  else
    c = contacts_for(st, fs::path{}, cfg, p.z0);
  am["contacts"] = c.source;
  prog.note("state " + file.string() + ": " + std::to_string(st.size()) + " rods, step " +
            std::to_string(st.step) + "; contacts " + c.source);

  RunAnalyzer ra(out_dir, p);
  const FrameAnalysis& fa = ra.add_frame(st, c.list, stem);
  prog.frame("analysis", 1, 1, stem);
  ra.finish();
  Outputs out;
  if (o.render) snapshot(st, stem, out_dir / "render", o.width, out);
  if (o.plots) {
    const std::string d = out_dir.string();
    run_plots({{"fig6_orientation", "fig6_orientation.py", {d, "--frame", stem}},
               {"fig7_contacts", "fig7_contacts.py", {d, "--frame", stem}},
               {"fig9_forces", "fig9_forces.py", {d, "--frame", stem}},
               {"fig12_sliding", "fig12_sliding.py", {d, "--frame", stem}}},
              out_dir / "plots", prog, out);
  }
  print_frame(stem.c_str(), fa);
  return finish_report(out_dir, am, out, o);
}

int impl_analyze_average(const Options& o) {
  Progress prog(o.progress);
  if (o.out.empty()) throw std::invalid_argument("analyze --average needs --out DIR");
  if (o.positional.empty()) throw std::invalid_argument("analyze --average needs at least one RUN_DIR");
  std::vector<RunInfo> runs;
  for (const auto& d : o.positional) {
    prog.note("loading " + d);
    runs.push_back(load_run(d, o));
  }
  // One absolute-height grid for the sliding profile of all runs.
  double z_top = 0;
  for (const auto& r : runs) {
    double zc = -std::numeric_limits<double>::infinity();
    for (const auto& x : r.settled.pos) zc = std::max(zc, x.z);
    z_top = std::max(z_top, zc - r.params.z0 + 0.5 * r.settled.shape.length + 1.0);
  }
  const double zb = runs.front().params.z_bin;
  const double z_max = zb * std::ceil(z_top / zb);
  std::vector<FrameAnalysis> frames;
  json am;
  am["mode"] = "average";
  am["runs"] = json::array();
  std::set<double> lengths, mus;
  for (std::size_t k = 0; k < runs.size(); ++k) {
    RunInfo& r = runs[k];
    r.params.z_max = z_max;
    frames.push_back(analyze_frame(r.settled, r.settled_contacts.list, r.params));
    prog.frame("average", k + 1, runs.size(), r.dir.string());
    lengths.insert(r.settled.shape.length);
    mus.insert(r.params.mu);
    am["runs"].push_back({{"dir", r.dir.string()},
                          {"settled", r.settled_file.string()},
                          {"N", r.settled.size()},
                          {"phi0", r.params.phi0},
                          {"mu", r.params.mu},
                          {"l", r.settled.shape.length},
                          {"contacts", r.settled_contacts.source}});
  }
  if (lengths.size() > 1 || mus.size() > 1)
    std::fprintf(
        stderr,
        "rodpile analyze: warning: averaging runs with different l or mu; the paper averages over phi0 and "
        "seeds at fixed l and mu\n");
  fs::create_directories(o.out);
  const FrameAnalysis avg = write_average(o.out, "settled", frames);
  AnalysisParams mp = runs.front().params;
  mp.phi0 = nan_value();
  mp.label = "average of " + std::to_string(runs.size()) + " runs";
  write_meta_json(fs::path(o.out) / "meta.json", runs.front().settled, mp);
  Outputs out;
  if (o.plots) {
    const std::string d = o.out;
    run_plots({{"fig6_orientation", "fig6_orientation.py", {d, "--frame", "settled"}},
               {"fig7_contacts", "fig7_contacts.py", {d, "--frame", "settled"}},
               {"fig9_forces", "fig9_forces.py", {d, "--frame", "settled"}},
               {"fig12_sliding", "fig12_sliding.py", {d, "--frame", "settled"}}},
              fs::path(o.out) / "plots", prog, out);
  }
  print_frame("average", avg);
  return finish_report(o.out, am, out, o);
}

}  // namespace

int analyze_run(const fs::path& dir, const AnalyzeOptions& o) { return impl_analyze_run(dir, o); }
int analyze_state(const fs::path& file, const AnalyzeOptions& o) { return impl_analyze_state(file, o); }
int analyze_average(const AnalyzeOptions& o) { return impl_analyze_average(o); }

}  // namespace rodpile::analysis
