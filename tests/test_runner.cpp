// The stage runner: resume after an interruption is bitwise identical to an uninterrupted run;
// stages record their results; the protocol invariants of issue 4 on a tiny column.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "analysis/outside.hpp"
#include "config/config.hpp"
#include "core/version.hpp"
#include "engine/simulation.hpp"
#include "io/contacts_dump.hpp"
#include "io/dump.hpp"
#include "protocol/prepare.hpp"
#include "protocol/runner.hpp"
#include "run/run_dir.hpp"
#include "test_helpers.hpp"

using namespace rodpile;
namespace fs = std::filesystem;
using namespace rodpile::testing;

TEST(Runner, ResumeIsBitwiseIdentical) {
  const RunConfig cfg = tiny();
  RunOptions a;
  a.out_dir = fresh_dir("straight");
  run_job(cfg, a);
  // Interrupt in the settle stage and again in the collapse stage, resuming each time.
  RunOptions b;
  b.out_dir = fresh_dir("interrupted");
  request_stop_after_steps(3210);
  EXPECT_THROW(run_job(cfg, b), Interrupted);
  request_stop_after_steps(6543);
  EXPECT_THROW(resume_job(b.out_dir, b), Interrupted);
  request_stop_after_steps(-1);
  resume_job(b.out_dir, b);
  const std::string fa = slurp(a.out_dir + "/final.dump");
  ASSERT_FALSE(fa.empty());
  EXPECT_EQ(fa, slurp(b.out_dir + "/final.dump")) << "final states differ";
  EXPECT_EQ(thermo_physics(a.out_dir), thermo_physics(b.out_dir));
  EXPECT_EQ(slurp(a.out_dir + "/collapse_nout.csv"), slurp(b.out_dir + "/collapse_nout.csv"));
  EXPECT_EQ(slurp(a.out_dir + "/traj/frame.000000004000.dump"),
            slurp(b.out_dir + "/traj/frame.000000004000.dump"));
  // The contact dumps too, and with them the slip accumulators (checkpoint sections PSLP, FSLP),
  // which must hold some slip for the comparison to mean anything.
  bool some_slip = false;
  for (const auto& e : fs::directory_iterator(a.out_dir + "/traj")) {
    const std::string name = e.path().filename().string();
    if (name.rfind("contacts.", 0) != 0) continue;
    EXPECT_EQ(slurp(e.path().string()), slurp(b.out_dir + "/traj/" + name)) << name;
    for (const ContactRecord& c : io::read_contacts_dump(e.path().string()).contacts) some_slip |= c.slip > 0;
  }
  EXPECT_TRUE(some_slip);
  // The wall-clock column counts on across the resumes (each process adds to the checkpointed
  // time), and the collapse stage's wall_s spans at least its rows in thermo.csv, though two
  // processes ran it (0.002 s: the column's 1 ms rounding).
  std::istringstream in(slurp(b.out_dir + "/thermo.csv"));
  std::string line;
  std::getline(in, line);  // header
  double prev = -1, first_collapse = -1, last = -1;
  while (std::getline(in, line)) {
    const double w = std::stod(line.substr(line.rfind(',') + 1));
    EXPECT_GE(w, prev) << line;
    prev = last = w;
    if (first_collapse < 0 && line.find(",collapse,") != std::string::npos) first_collapse = w;
  }
  const nlohmann::json sb = nlohmann::json::parse(slurp(b.out_dir + "/summary.json"));
  ASSERT_EQ(sb["stages"][2]["name"], "collapse");
  EXPECT_GE(sb["stages"][2]["wall_s"].get<double>(), last - first_collapse - 0.002);
  EXPECT_GE(sb["wall_s"].get<double>(), last - 0.002);
}

// rodpile run --branch: a branch with the checkpoint's own config continues bitwise as the parent
// run did; one with integration.dt halved keeps the stage clock (same end time, twice the steps).
TEST(Runner, BranchFromACheckpoint) {
  const RunConfig cfg = tiny();
  RunOptions parent;
  parent.out_dir = fresh_dir("branch_parent");
  request_stop_after_steps(9000);  // inside collapse (settle 6000 steps, collapse 4000)
  EXPECT_THROW(run_job(cfg, parent), Interrupted);
  request_stop_after_steps(-1);
  const std::string ck = fresh_dir("branch_ck");
  fs::create_directories(ck);
  fs::copy_file(parent.out_dir + "/checkpoint.bin", ck + "/checkpoint.bin");
  fs::copy_file(parent.out_dir + "/summary.json", ck + "/summary.json");
  resume_job(parent.out_dir, parent);
  RunOptions same;
  same.out_dir = fresh_dir("branch_same");
  const nlohmann::json s = branch_job(ck, {}, same);
  EXPECT_EQ(slurp(parent.out_dir + "/final.dump"), slurp(same.out_dir + "/final.dump"));
  EXPECT_EQ(slurp(parent.out_dir + "/collapse.contacts.dump"),
            slurp(same.out_dir + "/collapse.contacts.dump"));
  ASSERT_EQ(s["stages"].size(), 3u);  // the parent's prepare and settle, and the branch's collapse
  EXPECT_EQ(s["stages"][1]["name"], "settle");
  EXPECT_EQ(s["branch"]["stage"], "collapse");
  EXPECT_NEAR(s["branch"]["stage_time"].get<double>(), 30.0, 1e-9);
  RunOptions half;
  half.out_dir = fresh_dir("branch_dt_half");
  const nlohmann::json h = branch_job(ck, {"integration.dt = 0.005"}, half);
  EXPECT_NEAR(h["stages"][2]["end_time"].get<double>(), s["stages"][2]["end_time"].get<double>(), 1e-9);
  EXPECT_EQ(h["stages"][2]["steps"].get<std::int64_t>(), 8000);
  // A changed stage before the checkpoint's, and a checkpoint past the last stage, are refused.
  RunOptions bad;
  bad.out_dir = fresh_dir("branch_bad");
  EXPECT_THROW(branch_job(ck, {"run.stages = [\"prepare\", \"dynamics\", \"collapse\"]"}, bad), InputError);
  EXPECT_THROW(branch_job(parent.out_dir, {}, bad), InputError);
}

// A run directory of an older version, whose thermo.csv has fewer columns, resumes under today's
// header: the old rows get nan in the columns they lack, the new rows fill them.
// summary.json's "engines" lists every build that ran part of a run: a fresh run has its own, a
// resume under the same build adds nothing, one under another build (here a summary edited to
// name engine 0123abc, without the key, as summaries before it were) appends its hash; "git"
// keeps the first.
TEST(Runner, SummaryRecordsEveryEngineThatRanPartOfTheRun) {
  const RunConfig cfg = tiny();
  RunOptions a;
  a.out_dir = fresh_dir("engines");
  request_stop_after_steps(2000);
  EXPECT_THROW(run_job(cfg, a), Interrupted);
  const auto summary = [&] { return nlohmann::json::parse(slurp(a.out_dir + "/summary.json")); };
  EXPECT_EQ(summary()["engines"], nlohmann::json::array({kGitHash}));
  request_stop_after_steps(4000);
  EXPECT_THROW(resume_job(a.out_dir, a), Interrupted);
  EXPECT_EQ(summary()["engines"], nlohmann::json::array({kGitHash}));
  nlohmann::json s = summary();
  s["git"] = "0123abc";
  s.erase("engines");
  std::ofstream(a.out_dir + "/summary.json") << s.dump(2);
  request_stop_after_steps(-1);
  resume_job(a.out_dir, a);
  EXPECT_EQ(summary()["status"], "done");
  EXPECT_EQ(summary()["git"], "0123abc");
  EXPECT_EQ(summary()["engines"], nlohmann::json::array({"0123abc", kGitHash}));
}

TEST(Runner, ResumeUpgradesAnOlderThermoHeader) {
  const RunConfig cfg = tiny();
  RunOptions a;
  a.out_dir = fresh_dir("thermo_upgrade");
  request_stop_after_steps(3000);
  EXPECT_THROW(run_job(cfg, a), Interrupted);
  request_stop_after_steps(-1);
  // Rewrite it as the 12-column thermo.csv of before spring_cap_fraction and opening_fraction.
  std::istringstream in(slurp(a.out_dir + "/thermo.csv"));
  std::string line, old;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 14u) << line;
    f.erase(f.begin() + 9, f.begin() + 11);
    for (std::size_t k = 0; k < f.size(); ++k) old += (k ? "," : "") + f[k];
    old += "\n";
  }
  std::ofstream(a.out_dir + "/thermo.csv") << old;
  resume_job(a.out_dir, a);
  std::istringstream out(slurp(a.out_dir + "/thermo.csv"));
  std::getline(out, line);
  EXPECT_NE(line.find("sliding_fraction,spring_cap_fraction,opening_fraction,max_overlap"),
            std::string::npos);
  int old_rows = 0, new_rows = 0;
  while (std::getline(out, line)) {
    EXPECT_EQ(std::count(line.begin(), line.end(), ','), 13) << line;
    (line.find(",nan,nan,") != std::string::npos ? old_rows : new_rows) += 1;
  }
  EXPECT_GT(old_rows, 5);
  EXPECT_GT(new_rows, 5);
}

namespace {
/// Run cfg straight into `name` and again into `name`_resumed, interrupted after `stop_step` total
/// steps and resumed: the final state, thermo (but its wall-clock column) and `files` must agree
/// byte for byte.
void expect_resume_bitwise(const RunConfig& cfg, const std::string& straight, long long stop_step,
                           const std::vector<std::string>& files) {
  RunOptions b;
  b.out_dir = fresh_dir(fs::path(straight).filename().string() + "_resumed");
  request_stop_after_steps(stop_step);
  EXPECT_THROW(run_job(cfg, b), Interrupted);
  request_stop_after_steps(-1);
  resume_job(b.out_dir, b);
  EXPECT_EQ(slurp(straight + "/final.dump"), slurp(b.out_dir + "/final.dump"));
  EXPECT_EQ(thermo_physics(straight), thermo_physics(b.out_dir));
  for (const std::string& f : files) EXPECT_EQ(slurp(straight + "/" + f), slurp(b.out_dir + "/" + f)) << f;
}

}  // namespace

// [[walls]] in a run: a piston (a plane facing down) appears for the dynamics stage 2 d above the
// settled column's top and moves down at 0.01 d/tau for 250 tau, to 0.5 d below it. Its
// force is in thermo.csv (0 while absent, upwards once it presses), its contacts in the contact
// dump (id_j = -1 - wall id), and a run interrupted while it moves resumes bitwise identically.
TEST(Runner, APistonWallPressesTheSettledColumnAndResumesBitwise) {
  RunConfig ref = tiny();
  ref.run.stages = {"prepare", "settle"};
  ref.settle.t_max = 600.0;  // to rest (tiny's 60 leaves it falling)
  RunOptions r;
  r.out_dir = fresh_dir("piston_ref");
  const nlohmann::json sr = run_job(ref, r);
  const double top = sr["stages"][1]["floor_z"].get<double>() + sr["stages"][1]["h_max"].get<double>();

  RunConfig cfg = ref;
  cfg.run.stages = {"prepare", "settle", "dynamics"};
  cfg.dynamics.t_max = 300.0;
  WallSection piston;
  piston.name = "piston";
  piston.point = {0.0, 0.0, top + 2.0};
  piston.normal = {0.0, 0.0, -1.0};
  piston.velocity = {0.0, 0.0, -0.01};
  piston.move_stage = "dynamics";
  piston.move_time = 250.0;
  piston.stages = {"dynamics"};
  cfg.walls = {piston};
  cfg = finalize_config(cfg);
  RunOptions a;
  a.out_dir = fresh_dir("piston");
  run_job(cfg, a);
  std::istringstream in(slurp(a.out_dir + "/thermo.csv"));
  std::string line;
  std::getline(in, line);
  EXPECT_NE(line.find(",max_speed,wall_piston_fx,wall_piston_fy,wall_piston_fz,wall_s"), std::string::npos)
      << line;
  double fz_settle = 0, fz_end = 0;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 17u) << line;
    (f[2] == "settle" ? fz_settle : fz_end) = std::stod(f[15]);
  }
  EXPECT_EQ(fz_settle, 0.0);
  EXPECT_GT(fz_end, 1e-4);  // the rods push the piston up
  int piston_contacts = 0;
  for (const ContactRecord& c : io::read_contacts_dump(a.out_dir + "/dynamics.contacts.dump").contacts)
    piston_contacts += c.id_j == -2 ? 1 : 0;
  EXPECT_GT(piston_contacts, 3);
  // The settle is the reference run's (the piston is absent there).
  EXPECT_EQ(slurp(a.out_dir + "/settle.dump"), slurp(r.out_dir + "/settle.dump"));

  // 72000 steps: inside the dynamics stage, while the piston moves.
  expect_resume_bitwise(cfg, a.out_dir, 72000, {"dynamics.contacts.dump"});
}

TEST(Runner, RefusesToOverwriteACheckpointedRun) {
  RunConfig cfg = tiny();
  cfg.run.stages = {"prepare"};
  RunOptions a;
  a.out_dir = fresh_dir("overwrite");
  run_job(cfg, a);
  EXPECT_THROW(run_job(cfg, a), InputError);
}

// Issue 4 invariants: prepare reaches the requested phi0 with overlaps below tolerance; settle
// ends with the floor carrying the weight; N_out counts exactly the rods outside [y_lo, y_hi].
TEST(Runner, ProtocolInvariantsOnATinyColumn) {
  RunConfig cfg = tiny();
  cfg.settle.t_max = 3000;
  RunOptions a;
  a.out_dir = fresh_dir("protocol");
  const nlohmann::json s = run_job(cfg, a);
  const auto& prep = s["stages"][0];
  EXPECT_EQ(prep["name"], "prepare");
  EXPECT_NEAR(prep["phi0"].get<double>(), 0.2, 1e-3);  // N rounding only
  EXPECT_LT(prep["max_overlap"].get<double>(), cfg.prepare.max_overlap);
  // Issue 31: the report of the compress protocol (docs/config.md, [prepare]).
  EXPECT_EQ(prep["protocol"], "compress");
  EXPECT_EQ(prep["stop"], "overlap");
  EXPECT_TRUE(prep["overlaps_removed"].get<bool>());
  EXPECT_LE(prep["overlaps"]["max"].get<double>(), cfg.prepare.max_overlap);
  EXPECT_LE(prep["overlaps"]["q50"].get<double>(), prep["overlaps"]["q99"].get<double>());
  EXPECT_NEAR(prep["phi_start"].get<double>(), *cfg.prepare.phi_start, 1e-15);
  EXPECT_TRUE(prep["phi_jam"].is_null());
  EXPECT_EQ(prep["orientation"]["p_abs_cos"].size(), 10u);
  EXPECT_LT(std::fabs(prep["orientation"]["order_parameter"].get<double>()),
            3 * prep["orientation"]["order_parameter_error"].get<double>());
  const auto& settle = s["stages"][1];
  EXPECT_TRUE(settle["at_rest"].get<bool>()) << settle.dump();
  EXPECT_EQ(settle["stop"], "rest");
  // At rest the floor carries the whole weight: sum of floor normal forces = N m g (1e-3 rel.).
  EXPECT_NEAR(settle["floor_force_over_weight"].get<double>(), 1.0, 1e-3);
  EXPECT_GT(settle["phi_settled"].get<double>(), 0.2)
      << "a settled column is denser than the gas it came from";
  // N_out recount from the final state with an independent loop.
  const State fin = io::read_dump(a.out_dir + "/final.dump");
  const State set = io::read_dump(a.out_dir + "/settle.dump");
  std::size_t out = 0;
  for (const auto& p : fin.pos) out += (p.y < set.box.lo.y || p.y > set.box.hi.y) ? 1 : 0;
  EXPECT_EQ(s["stages"][2]["n_out"].get<std::size_t>(), out);
  // Opening y moved nothing: the first collapse frame equals the settled state's positions.
  EXPECT_FALSE(fin.box.periodic[1]);
}

// Issue 26, item 4: the creep plateau ends a settle whose KE has stopped falling below plateau_ke,
// before the strict rest criteria hold, and the summary says so. The same column with the plateau
// off settles to rest later; a t_max too short for either ends at "t_max".
TEST(Runner, SettleEndsAtRestAtThePlateauOrAtTMax) {
  RunConfig cfg = tiny();
  cfg.run.stages = {"prepare", "settle"};
  cfg.settle.t_max = 3000;
  RunOptions a;
  a.out_dir = fresh_dir("settle_rest");
  const nlohmann::json rest = run_job(cfg, a)["stages"][1];
  EXPECT_EQ(rest["stop"], "rest") << rest.dump();
  // The plateau: KE sampled every tau over 20 tau windows, a generous ceiling (1e-4 per rod, about
  // the KE of the falling tiny column's rebounds) and any drop below 50 % counting as "no longer
  // falling": it must stop the stage before the strict criteria do.
  cfg.settle.rest.plateau_window = 20;
  cfg.settle.rest.plateau_ke = 1e-4;
  cfg.settle.rest.plateau_drop = 0.5;
  RunOptions b;
  b.out_dir = fresh_dir("settle_plateau");
  const nlohmann::json plateau = run_job(cfg, b)["stages"][1];
  EXPECT_EQ(plateau["stop"], "plateau") << plateau.dump();
  EXPECT_FALSE(plateau["at_rest"].get<bool>());
  EXPECT_LE(plateau["plateau_ke_per_rod"].get<double>(), 1e-4);
  EXPECT_LT(plateau["end_time"].get<double>(), rest["end_time"].get<double>());
  // The windows are whole: the stage ended on a multiple of plateau_window (the settle starts at
  // t = 0: prepare takes no time).
  const double t = plateau["end_time"].get<double>();
  EXPECT_NEAR(std::fmod(t + 1e-9, 20.0), 0.0, 1e-6) << t;
  cfg.settle.rest.plateau_window = 0;
  cfg.settle.t_max = 5;
  RunOptions c;
  c.out_dir = fresh_dir("settle_tmax");
  EXPECT_EQ(run_job(cfg, c)["stages"][1]["stop"], "t_max");
}

// Issue 27: collapse.f_window ends a collapse once f = N_out/N has stopped changing: at the first
// stage time k W, k >= 2, with |f(k W) - f((k - 1) W)| <= f_change. The end is checked against
// the f(t) the stage itself records (collapse_nout.csv, sampled on a grid that holds every k W),
// and a run interrupted inside the stage and resumed ends at the same step with the same files.
TEST(Runner, CollapseEndsWhenFHasStoppedChanging) {
  RunConfig cfg = tiny();
  cfg.collapse.t_max = 400;
  cfg.collapse.nout_interval = 5;
  cfg.collapse.f_window = 20;
  cfg.collapse.f_change = 0.01;  // at most 1 of the tiny column's 150 rods per window
  RunOptions a;
  a.out_dir = fresh_dir("f_settled");
  const nlohmann::json s = run_job(cfg, a);
  const nlohmann::json& c = s["stages"][2];
  ASSERT_EQ(c["name"], "collapse");
  EXPECT_EQ(c["stop"], "f_settled") << c.dump();
  // The expected end from the recorded f(t): the first k >= 2 whose window changed f by <= 0.01.
  std::istringstream in(slurp(a.out_dir + "/collapse_nout.csv"));
  std::string line;
  std::getline(in, line);  // step,time,stage_time,n_out,f
  std::vector<std::pair<double, double>> ft;
  while (std::getline(in, line)) {
    std::vector<std::string> v;
    std::stringstream ls(line);
    for (std::string x; std::getline(ls, x, ',');) v.push_back(x);
    ft.emplace_back(std::stod(v[2]), std::stod(v[3]) / 150.0);  // n_out / N (f is printed to 6 digits)
  }
  double expect_end = -1, f_prev = 0, last_change = -1;
  for (const auto& [t, f] : ft) {
    const double k = std::round(t / 20.0);
    if (std::fabs(t - 20.0 * k) > 1e-6 || k < 1) continue;
    last_change = std::fabs(f - f_prev);
    if (k >= 2 && last_change <= 0.01 + 1e-12) {
      expect_end = t;
      break;
    }
    f_prev = f;
  }
  ASSERT_GT(expect_end, 0) << "the tiny column's f must settle within 400 tau";
  EXPECT_GT(expect_end, 40.0) << "some rods must leave in the windows before the end";
  EXPECT_NEAR(c["end_time"].get<double>() - s["stages"][1]["end_time"].get<double>(), expect_end, 1e-6);
  EXPECT_NEAR(c["f_change_last_window"].get<double>(), last_change, 1e-12);
  EXPECT_NEAR(ft.back().first, expect_end, 1e-6) << "the stage's last f(t) row is its end";
  // Interrupted inside the collapse (between two window ends) and resumed: the same end and files.
  RunOptions b;
  b.out_dir = fresh_dir("f_settled_resumed");
  request_stop_after_steps(static_cast<long long>(
      std::llround((s["stages"][1]["end_time"].get<double>() + 30) / cfg.integration.dt)));
  EXPECT_THROW(run_job(cfg, b), Interrupted);
  request_stop_after_steps(-1);
  const nlohmann::json sb = resume_job(b.out_dir, b);
  EXPECT_EQ(sb["stages"][2]["stop"], "f_settled");
  EXPECT_EQ(slurp(a.out_dir + "/final.dump"), slurp(b.out_dir + "/final.dump"));
  EXPECT_EQ(slurp(a.out_dir + "/collapse_nout.csv"), slurp(b.out_dir + "/collapse_nout.csv"));
  // Off (f_window = 0) the same column runs to t_max.
  cfg.collapse.f_window = 0;
  cfg.collapse.t_max = 60;
  RunOptions o;
  o.out_dir = fresh_dir("f_window_off");
  EXPECT_EQ(run_job(cfg, o)["stages"][2]["stop"], "t_max");
}

// Issue 8, item 4: the whole protocol (prepare minimiser, settle, collapse) gives bitwise the same
// trajectory on 1 and 2 OpenMP threads, also when a run interrupted on 2 threads is resumed on 1.
// N = 300 > the engine's serial cut-off (256 rods), so the parallel loops really run in parallel.
static void whole_protocol_invariant(const std::string& rule) {
  RunConfig cfg = tiny();
  cfg.contact.coulomb_rule = rule;
  cfg.floor.coulomb_rule = rule;
  cfg.system.rods = 300;
  cfg.system.lx.reset();  // the box follows from N and phi0
  cfg.settle.t_max = 40;
  cfg.collapse.t_max = 30;
  RunOptions one;
  one.out_dir = fresh_dir(std::string("threads1") + "_" + rule);
  one.threads = 1;
  run_job(cfg, one);
  RunOptions two = one;
  two.out_dir = fresh_dir(std::string("threads2") + "_" + rule);
  two.threads = 2;
  run_job(cfg, two);
  RunOptions mixed = two;
  mixed.out_dir = fresh_dir(std::string("threads_mixed") + "_" + rule);
  request_stop_after_steps(2500);  // inside settle, on 2 threads
  EXPECT_THROW(run_job(cfg, mixed), Interrupted);
  request_stop_after_steps(-1);
  mixed.threads = 1;
  resume_job(mixed.out_dir, mixed);
  for (const char* f :
       {"/prepare.dump", "/settle.dump", "/final.dump", "/collapse_nout.csv", "/settle.contacts.dump"}) {
    const std::string ref = slurp(one.out_dir + f);
    ASSERT_FALSE(ref.empty()) << f;
    EXPECT_EQ(ref, slurp(two.out_dir + f)) << f << ": 1 vs 2 threads";
    EXPECT_EQ(ref, slurp(mixed.out_dir + f)) << f << ": 2 threads interrupted, resumed on 1";
  }
  EXPECT_EQ(thermo_physics(one.out_dir), thermo_physics(two.out_dir));
  EXPECT_EQ(thermo_physics(one.out_dir), thermo_physics(mixed.out_dir));
}

TEST(Runner, WholeProtocolIsThreadAndRestartInvariant) { whole_protocol_invariant("spring"); }

// The same for the lammps Coulomb rule (issue 26, item 5): its springs, flags and slip
// accumulators are as independent of threads and restarts as the default rule's.
TEST(Runner, WholeProtocolIsThreadAndRestartInvariantLammpsRule) { whole_protocol_invariant("lammps"); }

namespace {
/// A tiny tube-lift run: 40 rods of l = 4 poured into a tube of D = 8 at phi0 = 0.1.
RunConfig tiny_tube() {
  RunConfig c = tiny();
  c.run.stages = {"prepare", "settle", "lift"};
  c.system.rods = 40;
  c.system.length = 4.0;
  c.system.phi0 = 0.1;
  c.system.lx.reset();
  c.prepare.phi_start.reset();
  c.prepare.protocol = "pour";
  c.tube.diameter = 8.0;
  c.settle.t_max = 1500.0;
  c.lift.t_max = 1500.0;
  c.tube.lift_speed = 0.05;
  return finalize_config(c);
}
}  // namespace

// The tube-lift workflow at tiny size: the pour places every rod wholly inside the tube without
// overlaps; at rest the floor and the tube carry the weight together (1e-3 relative), the whole
// of it on the floor in a frictionless tube, a share of it on a frictional one; the lift
// writes lift_nout.csv and the tube's force columns, and a run interrupted while the tube rises
// resumes bitwise identically.
TEST(Runner, TubeLiftPoursSettlesLiftsAndResumesBitwise) {
  for (const double mu : {0.0, 0.5}) {
    RunConfig c = tiny_tube();
    c.run.stages = {"prepare", "settle"};
    c.tube.mu = mu;
    c.contact.mu = 0.5;
    RunOptions o;
    o.out_dir = fresh_dir("tube_settle");
    const nlohmann::json s = run_job(c, o);
    const nlohmann::json& st = s["stages"][1];
    ASSERT_EQ(st["tube_rods"], 40);
    const State prep = io::read_dump(o.out_dir + "/prepare.dump");
    for (std::size_t i = 0; i < prep.size(); ++i)
      for (const double sgn : {-1.0, 1.0}) {
        const Vec3 e = prep.pos[i] + sgn * prep.shape.half_length() * prep.axis(i);
        EXPECT_LE(std::hypot(e.x - 8.0, e.y - 8.0) + 0.5, 4.0 + 1e-12) << i;
      }
    EXPECT_GE(smallest_gap(prep), 0.0);
    EXPECT_EQ(st["stop"], "rest");
    // At rest the floor and the tube carry the weight W together: floor_share = 1 + F_tube,z / W
    // (F_tube: the rods' force on the tube); a frictionless tube carries none of it.
    const double floor_share = st["floor_force_over_weight"].get<double>(), W = 40 * 1e-3;
    std::istringstream th(slurp(o.out_dir + "/thermo.csv"));
    std::string row, last;
    while (std::getline(th, row)) last = row;
    std::vector<std::string> f;
    std::stringstream ss(last);
    for (std::string x; std::getline(ss, x, ',');) f.push_back(x);
    ASSERT_EQ(f.size(), 17u);
    const double tube_fz = std::stod(f[15]);
    EXPECT_NEAR(floor_share, 1.0 + tube_fz / W, 1e-3);
    if (mu == 0.0)
      EXPECT_NEAR(floor_share, 1.0, 1e-3);
    else
      EXPECT_GT(std::fabs(tube_fz), 0.01 * W);
  }
  const RunConfig cfg = tiny_tube();
  RunOptions a;
  a.out_dir = fresh_dir("tube_lift");
  const nlohmann::json s = run_job(cfg, a);
  const nlohmann::json& lift = s["stages"][2];
  EXPECT_GT(lift["lift_clear_time"].get<double>(), 0.0);
  EXPECT_GE(lift["f"].get<double>(), 0.0);
  EXPECT_EQ(lift["collapsed"].get<bool>(), lift["f"].get<double>() > cfg.tube.collapse_f);
  std::istringstream in(slurp(a.out_dir + "/lift_nout.csv"));
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line + "\n", rundir::kNoutHeader);
  int rows = 0;
  while (std::getline(in, line)) ++rows;
  EXPECT_GT(rows, 20);
  EXPECT_NE(slurp(a.out_dir + "/thermo.csv").find(",wall_tube_fx,wall_tube_fy,wall_tube_fz,wall_s"),
            std::string::npos);
  // 50 tau into the lift, while the tube rises (it clears the pile after lift_clear_time).
  ASSERT_GT(lift["lift_clear_time"].get<double>(), 50.0);
  expect_resume_bitwise(cfg, a.out_dir, s["stages"][1]["steps"].get<long long>() + 5000, {"lift_nout.csv"});
}
