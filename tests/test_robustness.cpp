// Nothing lost, nothing mixed (issue 30): one test group per class of fault. Each test names the
// class it guards in its suite name:
//   Lock*      one writer per directory (run and sweep directories)
//   WriteFail* no silent write failure (every output checked; the run stops after a checkpoint)
//   Convert*   checked conversions (durations to steps, derived quantities)
//   StateFile* strict state files (system.from and every dump read)
//   Resume*    resume and overwrite that say what they do
//   Cli*       the command line checks what the config checks
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include "config/config.hpp"
#include "engine/simulation.hpp"
#include "io/atomic_file.hpp"
#include "io/contacts_dump.hpp"
#include "io/dir_lock.hpp"
#include "io/dump.hpp"
#include "io/text_io.hpp"
#include "protocol/runner.hpp"
#include "sweep/sweep_spec.hpp"
#include "test_helpers.hpp"

using namespace rodpile;
namespace fs = std::filesystem;
using namespace rodpile::testing;

namespace {

/// A pid that is certainly not running: a child that has exited and been reaped.
long dead_pid() {
  const pid_t p = fork();
  if (p == 0) _exit(0);
  int st = 0;
  waitpid(p, &st, 0);
  return static_cast<long>(p);
}

std::string host() {
  char b[256] = {};
  gethostname(b, sizeof b - 1);
  return b;
}

std::string lock_text(long pid, const std::string& h, unsigned long long start = 0) {
  return "pid " + std::to_string(pid) + "\nhost " + h + "\nstart " + std::to_string(start) +
         "\nsince 2026-01-01T00:00:00Z\ncommand rodpile run\n";
}

template <class F>
std::string error_of(F&& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

}  // namespace

// ---- one writer per directory

TEST(LockOneWriter, ASecondWriterIsRefusedNamingTheHolder) {
  const std::string d = fresh_dir("lock_second");
  fs::create_directories(d);
  {
    io::DirLock a(d, "run directory", "rodpile run");
    try {
      io::DirLock b(d, "run directory", "rodpile run");
      FAIL() << "a second lock was granted";
    } catch (const io::LockedError& e) {
      EXPECT_EQ(e.holder.pid, static_cast<long>(getpid()));
      EXPECT_NE(std::string(e.what()).find("pid " + std::to_string(getpid())), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(host()), std::string::npos) << e.what();
    }
    EXPECT_TRUE(io::lock_holder(d).has_value());
  }
  // Released on scope exit: the next writer gets it.
  EXPECT_FALSE(fs::exists(d + "/" + io::kLockFile));
  EXPECT_FALSE(io::lock_holder(d).has_value());
  io::DirLock c(d, "run directory", "rodpile run");
  EXPECT_TRUE(c.note().empty());
}

TEST(LockOneWriter, AStaleLockOfADeadProcessIsReplaced) {
  const std::string d = fresh_dir("lock_stale");
  fs::create_directories(d);
  spit(d + "/" + io::kLockFile, lock_text(dead_pid(), host()));
  EXPECT_FALSE(io::lock_holder(d).has_value());
  io::DirLock a(d, "run directory", "rodpile run");
  EXPECT_NE(a.note().find("stale"), std::string::npos) << a.note();
  EXPECT_NE(slurp(d + "/" + io::kLockFile).find("pid " + std::to_string(getpid())), std::string::npos);
}

TEST(LockOneWriter, APidReusedByAnotherProcessCountsAsStale) {
  // Our own pid, but a start time that is not ours: the recorded process is gone.
  const std::string d = fresh_dir("lock_reuse");
  fs::create_directories(d);
  spit(d + "/" + io::kLockFile, lock_text(getpid(), host(), 1));
  EXPECT_FALSE(io::lock_holder(d).has_value());
  EXPECT_NO_THROW(io::DirLock(d, "run directory", "rodpile run"));
}

TEST(LockOneWriter, ALockFromAnotherHostIsReportedAndBrokenOnlyOnRequest) {
  const std::string d = fresh_dir("lock_host");
  fs::create_directories(d);
  spit(d + "/" + io::kLockFile, lock_text(dead_pid(), "another-host.example"));
  ASSERT_TRUE(io::lock_holder(d).has_value());
  const std::string e = error_of([&] { io::DirLock a(d, "run directory", "rodpile run"); });
  EXPECT_NE(e.find("another-host.example"), std::string::npos) << e;
  EXPECT_NE(e.find("--break-lock"), std::string::npos) << e;
  EXPECT_NE(slurp(d + "/" + io::kLockFile).find("another-host.example"), std::string::npos)
      << "lock was broken";
  io::DirLock b(d, "run directory", "rodpile run", /*break_lock=*/true);
  EXPECT_NE(b.note().find("broke the lock"), std::string::npos) << b.note();
}

TEST(LockOneWriter, TwoResumesAtOnceDoNotDoubleTheLogs) {
  // The example of the issue: a second `run --resume DIR` while the first one writes.
  const RunConfig cfg = tiny();
  RunOptions a;
  a.out_dir = fresh_dir("lock_resume");
  request_stop_after_steps(3000);
  EXPECT_THROW(run_job(cfg, a), Interrupted);
  request_stop_after_steps(-1);
  const std::string thermo = slurp(a.out_dir + "/thermo.csv");
  {
    io::DirLock holder(a.out_dir, "run directory", "rodpile run");  // "the first resume"
    EXPECT_THROW(resume_job(a.out_dir, a), io::LockedError);
    EXPECT_THROW(run_job(cfg, a), io::LockedError);
  }
  EXPECT_EQ(slurp(a.out_dir + "/thermo.csv"), thermo) << "the refused writer touched thermo.csv";
  resume_job(a.out_dir, a);
  EXPECT_FALSE(fs::exists(a.out_dir + "/" + io::kLockFile)) << "lock not released at the end";
}

// ---- no silent write failure

TEST(WriteFailEveryWriter, AFullDeviceIsAnErrorNamingTheFile) {
  // /dev/full accepts open() and fails every write with ENOSPC.
  const auto expect_named = [](const std::string& what) {
    EXPECT_NE(what.find("/dev/full"), std::string::npos) << what;
  };
  try {
    io::append_file("/dev/full", "step,time\n");
    ADD_FAILURE() << "append_file";
  } catch (const io::WriteError& e) {
    expect_named(e.what());
  }
  try {
    io::detail::write_text_file("/dev/full", std::string(100000, 'x'));
    ADD_FAILURE() << "write_text_file";
  } catch (const io::WriteError& e) {
    expect_named(e.what());
  }
  // Atomic writers cannot even create their temporary beside a missing directory.
  EXPECT_THROW(io::write_text_atomic("/nonexistent-dir/summary.json", [](std::ostream& f) { f << "{}"; }),
               io::WriteError);
}

TEST(WriteFailRun, AFailedFrameStopsTheRunAfterACheckpointAndResumesIdentically) {
  const RunConfig cfg = tiny();
  RunOptions a;
  a.out_dir = fresh_dir("wf_straight");
  run_job(cfg, a);
  // The same run, whose traj/ becomes unwritable in the middle of the settle stage.
  RunOptions b;
  b.out_dir = fresh_dir("wf_broken");
  request_stop_after_steps(2500);
  EXPECT_THROW(run_job(cfg, b), Interrupted);
  request_stop_after_steps(-1);
  fs::rename(b.out_dir + "/traj", b.out_dir + "/traj.away");
  spit(b.out_dir + "/traj", "not a directory\n");
  std::string what;
  try {
    resume_job(b.out_dir, b);
    FAIL() << "the run went on without its frames";
  } catch (const io::WriteError& e) {
    what = e.what();
  }
  EXPECT_NE(what.find("traj/frame.000000004000.dump"), std::string::npos) << what;
  EXPECT_NE(what.find("checkpoint written at step 4000"), std::string::npos) << what;
  const auto summary = nlohmann::json::parse(slurp(b.out_dir + "/summary.json"));
  EXPECT_EQ(summary["status"], "failed");
  EXPECT_NE(summary["error"].get<std::string>().find("traj/frame"), std::string::npos);
  // Room made: the resumed run redoes the failed step's outputs, and the files equal the
  // uninterrupted run's.
  fs::remove(b.out_dir + "/traj");
  fs::rename(b.out_dir + "/traj.away", b.out_dir + "/traj");
  resume_job(b.out_dir, b);
  EXPECT_EQ(slurp(a.out_dir + "/final.dump"), slurp(b.out_dir + "/final.dump"));
  EXPECT_EQ(thermo_physics(a.out_dir), thermo_physics(b.out_dir));
  EXPECT_EQ(slurp(a.out_dir + "/collapse_nout.csv"), slurp(b.out_dir + "/collapse_nout.csv"));
  for (const char* f : {"/traj/frame.000000004000.dump", "/traj/contacts.000000004000.dump"})
    EXPECT_EQ(slurp(a.out_dir + f), slurp(b.out_dir + f)) << f;
  EXPECT_EQ(nlohmann::json::parse(slurp(b.out_dir + "/summary.json"))["status"], "done");
}

// ---- checked conversions

TEST(ConvertDurations, AStepCountThatDoesNotFitIsANamedError) {
  const std::string e = error_of([] { parse_config_string("[settle]\nt_max = 1e17\n", "t.toml"); });
  EXPECT_NE(e.find("settle.t_max = 1e+17"), std::string::npos) << e;
  EXPECT_NE(e.find("2^53"), std::string::npos) << e;
  const std::string d = error_of([] { parse_config_string("[output]\ndump_interval = 1e300\n", "t.toml"); });
  EXPECT_NE(d.find("output.dump_interval"), std::string::npos) << d;
}

TEST(ConvertDurations, AnIntervalShorterThanOneStepIsANamedError) {
  for (const char* key : {"output.dump_interval", "output.thermo_interval", "collapse.nout_interval",
                          "settle.check_interval", "output.slip_window", "dynamics.t_max"}) {
    const std::string k(key);
    const std::string e = error_of([&] { parse_config_string("", "t.toml", {k + " = 1e-5"}); });
    EXPECT_NE(e.find(k + " = 1e-05"), std::string::npos) << e;
    EXPECT_NE(e.find("shorter than one step"), std::string::npos) << e;
  }
  EXPECT_NO_THROW(parse_config_string("", "t.toml", {"output.dump_interval = 0"}));     // 0 = off
  EXPECT_NO_THROW(parse_config_string("", "t.toml", {"output.dump_interval = 0.01"}));  // one step
}

TEST(ConvertDerived, AnExtremeMassIsRefusedWhereItIsGiven) {
  for (const char* m : {"1e-320", "1e300", "1e-200"}) {
    const std::string e =
        error_of([&] { parse_config_string("", "t.toml", {std::string("system.mass = ") + m}); });
    EXPECT_NE(e.find("system.mass"), std::string::npos) << m << ": " << e;
  }
  EXPECT_NO_THROW(parse_config_string("", "t.toml", {"system.mass = 31.9"}));
  // The column's weight N m g, made from three keys, is checked where it is made.
  const std::string w = error_of([] {
    parse_config_string("", "t.toml", {"system.mass = 1e100", "gravity.g = 1e300"});
  });
  EXPECT_NE(w.find("gravity.g = 1e+300"), std::string::npos) << w;
  EXPECT_NE(w.find("N m g"), std::string::npos) << w;
}

// ---- strict state files

namespace {
/// A two-rod dump whose header count and rows can be set independently.
std::string two_rods(int count, const std::string& rows) {
  return "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ATOMS\n" + std::to_string(count) +
         "\nITEM: BOX BOUNDS pp pp ff\n0 20\n0 20\n0 20\nITEM: ATOMS id x y z quatw quati quatj quatk\n" +
         rows;
}
const std::string kRow1 = "1 5 5 5 1 0 0 0\n", kRow2 = "2 9 9 5 1 0 0 0\n", kRow3 = "3 13 13 5 1 0 0 0\n";

/// The message with which `read` refuses `text` (written to a scratch file), "" when it accepts it.
template <class Read>
std::string read_error(const std::string& name, const std::string& text, Read read) {
  const std::string p = (fs::temp_directory_path() / ("rodpile_robust_" + name + ".dump")).string();
  spit(p, text);
  return error_of([&] { read(p); });
}
std::string read_error(const std::string& name, const std::string& text) {
  return read_error(name, text, [](const std::string& p) { io::read_dump(p); });
}
}  // namespace

TEST(StateFileStrict, DuplicateIdsAreRefusedWithTheLine) {
  const std::string e = read_error("dup", two_rods(2, kRow1 + "1 9 9 5 1 0 0 0\n"));
  EXPECT_NE(e.find("duplicate rod id 1"), std::string::npos) << e;
  EXPECT_NE(e.find(":11:"), std::string::npos) << e;  // the second row
}

TEST(StateFileStrict, AHeaderCountThatDisagreesWithTheRowsIsRefusedEitherWay) {
  const std::string more = read_error("more", two_rods(2, kRow1 + kRow2 + kRow3));
  EXPECT_NE(more.find("has more rows"), std::string::npos) << more;
  EXPECT_NE(more.find(":12:"), std::string::npos) << more;
  const std::string fewer = read_error("fewer", two_rods(3, kRow1 + kRow2));
  EXPECT_NE(fewer.find("expected 3 atom rows, found 2"), std::string::npos) << fewer;
  // Fewer rows followed by another frame: the next header is not taken for a row.
  const std::string next = read_error("fewer_next", two_rods(3, kRow1 + kRow2) + two_rods(2, kRow1 + kRow2));
  EXPECT_NE(next.find("has only 2 rows"), std::string::npos) << next;
  EXPECT_EQ(read_error("exact", two_rods(2, kRow1 + kRow2) + two_rods(2, kRow1 + kRow2)), "");
}

TEST(StateFileStrict, ZeroNormQuaternionsAreRefused) {
  const std::string e = read_error("quat", two_rods(2, kRow1 + "2 9 9 5 0 0 0 0\n"));
  EXPECT_NE(e.find("rod id 2"), std::string::npos) << e;
  EXPECT_NE(e.find("zero or non-finite norm"), std::string::npos) << e;
  EXPECT_NE(e.find(":11:"), std::string::npos) << e;
}

TEST(StateFileStrict, ACountOfZeroOrAboveTheLimitIsRefusedBeforeAllocating) {
  const std::string zero = read_error("zero", two_rods(0, ""));
  EXPECT_NE(zero.find("is 0"), std::string::npos) << zero;
  // 10^15 rows would need petabytes: the count alone is refused, at once.
  std::string text = two_rods(1, kRow1);
  text.replace(text.find("ATOMS\n1\n") + 6, 1, "1000000000000000");
  const std::string huge = read_error("huge", text);
  EXPECT_NE(huge.find("above the limit of 50000000"), std::string::npos) << huge;
}

TEST(StateFileStrict, ContactDumpCountsAreCheckedAgainstTheRows) {
  // Found by tests/test_fuzz.cpp (kept in tests/fuzz/contacts/): a count of 2^63 - 1 allocated.
  const std::string head =
      "ITEM: TIMESTEP\n0\nITEM: NUMBER OF ENTRIES\n%\nITEM: BOX BOUNDS pp pp ff\n0 9\n0 9\n0 9\n"
      "ITEM: ENTRIES id_i id_j cap\n";
  const auto frame = [&](const std::string& count, const std::string& rows) {
    std::string h = head;
    h.replace(h.find('%'), 1, count);
    return h + rows;
  };
  const auto read = [](const std::string& name, const std::string& text) {
    return read_error(name, text, [](const std::string& p) { io::read_contacts_dump(p); });
  };
  const std::string huge = read("c_huge", frame("9223372036854775807", "1 2 -1\n"));
  EXPECT_NE(huge.find("expected 9223372036854775807 entry rows, found 1"), std::string::npos) << huge;
  const std::string more = read("c_more", frame("1", "1 2 -1\n3 4 -1\n"));
  EXPECT_NE(more.find("has more rows"), std::string::npos) << more;
  const std::string cap = read("c_cap", frame("1", "1 -1 7\n"));
  EXPECT_NE(cap.find("expected -1 to 5, found 7"), std::string::npos) << cap;
  EXPECT_EQ(read("c_ok", frame("2", "1 2 -1\n3 -1 1\n")), "");
}

TEST(StateFileStrict, AnInitialStateMustLieInsideItsLateralWalls) {
  // y non-periodic (as after a collapse): rod 2 beyond y_hi is refused as an initial state, with
  // its line; z non-periodic stays open (settled columns extend below their box).
  std::string text = two_rods(2, kRow1 + "2 9 25 -3 1 0 0 0\n");
  text.replace(text.find("pp pp ff"), 8, "pp ff ff");
  const std::string p = (fs::temp_directory_path() / "rodpile_robust_outside.dump").string();
  spit(p, text);
  EXPECT_NO_THROW(io::read_dump(p));  // any frame of a run may have rods beyond its bounds
  const std::string e = error_of([&] { io::read_initial_state(p); });
  EXPECT_NE(e.find("rod id 2 at y = 25"), std::string::npos) << e;
  EXPECT_NE(e.find(":11:"), std::string::npos) << e;
  EXPECT_EQ(e.find("z axis"), std::string::npos) << e;
  text.replace(text.find("9 25 -3"), 7, "9 15 -3");
  spit(p, text);
  EXPECT_NO_THROW(io::read_initial_state(p)) << "z = -3 below the box must be accepted";
}

TEST(StateFileStrict, SystemFromRefusesABadStateBeforeAnyWork) {
  const std::string p = (fs::temp_directory_path() / "rodpile_robust_from_dup.dump").string();
  spit(p, two_rods(2, kRow1 + "1 9 9 5 1 0 0 0\n"));
  const RunConfig cfg = parse_config_string("[run]\nthreads = 1\n[system]\nfrom = \"" + p +
                                                "\"\nrods = 2\nlx = 20.0\nlength = 0.0\naspect = 1.0\n"
                                                "[output]\nprogress = \"off\"\n",
                                            "from.toml");
  RunOptions a;
  a.out_dir = fresh_dir("from_dup");
  const std::string e = error_of([&] { run_job(cfg, a); });
  EXPECT_NE(e.find("duplicate rod id 1"), std::string::npos) << e;
  EXPECT_FALSE(fs::exists(a.out_dir + "/checkpoint.bin"));
}

// ---- resume and overwrite

TEST(ResumeSaysWhat, AFinishedRunIsReportedAsFinished) {
  RunConfig cfg = tiny();
  cfg.run.stages = {"prepare"};
  RunOptions a;
  a.out_dir = fresh_dir("resume_done");
  run_job(cfg, a);
  const std::string thermo = slurp(a.out_dir + "/thermo.csv");
  try {
    resume_job(a.out_dir, a);
    FAIL() << "resume of a finished run returned normally";
  } catch (const AlreadyFinished& e) {
    EXPECT_NE(std::string(e.what()).find("is finished"), std::string::npos) << e.what();
  }
  EXPECT_EQ(slurp(a.out_dir + "/thermo.csv"), thermo);
}

TEST(ResumeSaysWhat, MissingDirectoriesFilesAndCheckpointsHaveTheirOwnMessages) {
  RunOptions a;
  const std::string none = fresh_dir("resume_none");
  EXPECT_NE(error_of([&] { resume_job(none, a); }).find("does not exist"), std::string::npos);
  const std::string file = none + ".txt";
  spit(file, "x");
  EXPECT_NE(error_of([&] { resume_job(file, a); }).find("is not a directory"), std::string::npos);
  fs::create_directories(none);
  EXPECT_NE(error_of([&] { resume_job(none, a); }).find("holds no run"), std::string::npos);
  // Killed before its first checkpoint (during prepare): say so and how to restart.
  spit(none + "/config.toml", to_toml(tiny()));
  const std::string e = error_of([&] { resume_job(none, a); });
  EXPECT_NE(e.find("before its first"), std::string::npos) << e;
  EXPECT_NE(e.find("--overwrite"), std::string::npos) << e;
  fs::create_directories(none + "/checkpoint.bin");
  EXPECT_NE(error_of([&] { resume_job(none, a); }).find("not a regular file"), std::string::npos);
}

TEST(ResumeSaysWhat, AnEditedConfigIsRefusedUnlessEveryChangeIsAllowed) {
  const RunConfig cfg = tiny();
  RunOptions a;
  a.out_dir = fresh_dir("resume_edit");
  request_stop_after_steps(7000);  // in the collapse stage (settle is 6000 steps)
  EXPECT_THROW(run_job(cfg, a), Interrupted);
  request_stop_after_steps(-1);
  const std::string orig = slurp(a.out_dir + "/config.toml");
  const auto edit = [&](const std::vector<std::string>& sets) {
    spit(a.out_dir + "/config.toml", to_toml(parse_config_string(orig, "c", sets)));
  };
  edit({"contact.mu = 0.3", "settle.t_max = 50.0"});
  const std::string e = error_of([&] { resume_job(a.out_dir, a); });
  EXPECT_NE(e.find("contact.mu: 0.1 -> 0.3   (not allowed)"), std::string::npos) << e;
  EXPECT_NE(e.find("settle.t_max: 60.0 -> 50.0   (not allowed)"), std::string::npos) << e;
  EXPECT_NE(e.find("2 of the changes"), std::string::npos) << e;
  // Output keys, threads and the current stage's t_max may change.
  edit({"output.thermo_interval = 4.0", "run.threads = 2", "collapse.t_max = 30.0"});
  const nlohmann::json s = resume_job(a.out_dir, a);
  EXPECT_NEAR(s["stages"][2]["end_time"].get<double>() - s["stages"][1]["end_time"].get<double>(), 30.0,
              1e-6);
}

TEST(ResumeSaysWhat, AResumedStageNeverRepeatsItsFirstThermoRow) {
  // Killed just after the settle -> collapse boundary checkpoint, before any other: the resumed
  // collapse starts at its step 0, whose first row the killed process had already written.
  const RunConfig cfg = tiny();
  RunOptions a;
  a.out_dir = fresh_dir("row_straight");
  run_job(cfg, a);
  RunOptions b;
  b.out_dir = fresh_dir("row_crash");
  simulate_crash_after_steps(6000 + 250);
  EXPECT_THROW(run_job(cfg, b), SimulatedCrash);
  simulate_crash_after_steps(-1);
  spit(b.out_dir + "/thermo.csv.tmp.999999", "left by a killed writer");
  resume_job(b.out_dir, b);
  EXPECT_EQ(thermo_physics(a.out_dir), thermo_physics(b.out_dir));
  EXPECT_EQ(slurp(a.out_dir + "/collapse_nout.csv"), slurp(b.out_dir + "/collapse_nout.csv"));
  EXPECT_FALSE(fs::exists(b.out_dir + "/thermo.csv.tmp.999999")) << "leftover temporary not cleaned up";
}

TEST(ResumeSaysWhat, OverwriteRemovesTheOldRunsFiles) {
  RunConfig cfg = tiny();
  RunOptions a;
  a.out_dir = fresh_dir("overwrite_clean");
  run_job(cfg, a);
  ASSERT_TRUE(fs::exists(a.out_dir + "/traj/frame.000000004000.dump"));
  spit(a.out_dir + "/config.input.toml", "# a sweep's input, not the run's: kept\n");
  cfg.run.stages = {"prepare"};
  a.overwrite = true;
  run_job(cfg, a);
  EXPECT_FALSE(fs::exists(a.out_dir + "/traj/frame.000000004000.dump"));
  EXPECT_FALSE(fs::exists(a.out_dir + "/collapse_nout.csv"));
  EXPECT_FALSE(fs::exists(a.out_dir + "/settle.dump"));
  EXPECT_TRUE(fs::exists(a.out_dir + "/config.input.toml"));
  EXPECT_EQ(nlohmann::json::parse(slurp(a.out_dir + "/summary.json"))["stages"].size(), 1u);
}

// ---- the command line checks what the config checks (the CLI half is tests/cli/test_run_cli.sh)

TEST(CliChecks, AConfigPathThatIsADirectoryIsAnError) {
  const std::string d = fresh_dir("cfg_dir");
  fs::create_directories(d);
  const std::string e = error_of([&] { parse_config_file(d); });
  EXPECT_NE(e.find("is a directory"), std::string::npos) << e;
}

TEST(CliChecks, ASweepWithoutPointsIsAnError) {
  for (const char* vary :
       {"\"contact.mu\" = []", "\"contact.mu\" = { start = 0.5, stop = 0.1, step = 0.1 }"}) {
    const std::string e = error_of([&] {
      sweep::parse_sweep_string(std::string("[base.system]\nrods = 10\n[sweep]\nmode = \"product\"\n"
                                            "[sweep.vary]\n") +
                                    vary + "\n",
                                "empty.toml", "/tmp");
    });
    EXPECT_NE(e.find("contact.mu"), std::string::npos) << vary << ": " << e;
    EXPECT_NE(e.find("configuration error"), std::string::npos) << vary << ": " << e;
  }
}

// A compression stopped inside a FIRE minimisation (SIGTERM, here request_stop_after_steps, which
// counts FIRE iterations inside prepare) writes a checkpoint there; the resumed run's prepare
// state and report are bitwise those of the uninterrupted run, for stops before the first
// iteration, inside the intermediate steps, after phi_jam, near the end, and for a run stopped
// twice. The packing is compressed past its jamming density (phi_jam set; the step after it goes
// straight to phi0), so both branches of the compression are crossed by a resume.
TEST(ResumeSaysWhat, ACompressionStoppedInsideFireResumesBitwise) {
  RunConfig cfg = tiny();
  cfg.run.stages = {"prepare"};
  cfg.system.phi0 = 0.5;
  cfg.system.lx.reset();
  cfg.prepare.phi_start = 0.3;
  cfg.prepare.max_overlap = 1e-300;  // reached only when no rods touch: FIRE works in every step
  cfg = finalize_config(cfg);
  RunOptions a;
  a.out_dir = fresh_dir("prep_straight");
  const nlohmann::json ref = run_job(cfg, a)["stages"][0];
  ASSERT_FALSE(ref["phi_jam"].is_null()) << ref.dump();
  ASSERT_GT(ref["compression_steps"].get<int>(), 5) << ref.dump();
  const long long total = ref["minimizer_steps"].get<long long>();
  ASSERT_GT(total, 300) << ref.dump();
  const std::string dump = slurp(a.out_dir + "/prepare.dump");
  const std::vector<std::vector<long long>> cases{{0}, {25}, {130}, {total / 2, total / 5}, {total - 10}};
  for (const std::vector<long long>& stops : cases) {
    RunOptions b;
    b.out_dir = fresh_dir("prep_stopped");
    std::string label = "stops at";
    for (long long s : stops) label.append(1, ' ').append(std::to_string(s));
    request_stop_after_steps(stops[0]);
    EXPECT_THROW(run_job(cfg, b), Interrupted) << label;
    for (std::size_t k = 1; k < stops.size(); ++k) {
      request_stop_after_steps(stops[k]);
      EXPECT_THROW(resume_job(b.out_dir, b), Interrupted) << label;
    }
    request_stop_after_steps(-1);
    ASSERT_TRUE(fs::exists(b.out_dir + "/checkpoint.bin")) << label;
    const nlohmann::json got = resume_job(b.out_dir, b)["stages"][0];
    EXPECT_EQ(slurp(b.out_dir + "/prepare.dump"), dump) << label;
    for (const char* k : {"minimizer_steps", "compression_steps", "energy", "max_overlap", "max_force",
                          "max_torque", "phi_jam", "phi0", "rsa_trials_per_rod", "stop"})
      EXPECT_EQ(got[k], ref[k]) << label << ": " << k;
    EXPECT_NE(slurp(b.out_dir + "/log.txt").find("going on with the compression from its checkpoint"),
              std::string::npos)
        << label;
  }
  // A crash (nothing written at the moment it dies) with a checkpoint every few iterations
  // (output.checkpoint_interval of wall time, here so small that every iteration writes one):
  // the resume from the last periodic checkpoint is bitwise the same too.
  cfg.output.checkpoint_interval = 1e-9;
  RunOptions c;
  c.out_dir = fresh_dir("prep_crashed");
  simulate_crash_after_steps(total / 3);
  EXPECT_THROW(run_job(cfg, c), SimulatedCrash);
  simulate_crash_after_steps(-1);
  ASSERT_TRUE(fs::exists(c.out_dir + "/checkpoint.bin"));
  ASSERT_TRUE(fs::exists(c.out_dir + "/summary.json"));
  resume_job(c.out_dir, c);
  EXPECT_EQ(slurp(c.out_dir + "/prepare.dump"), dump) << "after a crash";
}
