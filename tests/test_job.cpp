// Job: a run driven piece by piece (the Python interface's engine room). Whatever the pieces, the
// files equal those of one uninterrupted run_job, byte for byte (thermo.csv without its wall
// clock); a pause leaves a checkpoint that `--resume` continues; the progress callback sees the
// run and can stop it as SIGINT does.
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <vector>

#include "config/config.hpp"
#include "engine/simulation.hpp"
#include "protocol/runner.hpp"
#include "test_helpers.hpp"

using namespace rodpile;
namespace fs = std::filesystem;
using namespace rodpile::testing;

namespace {

const char* const kFiles[] = {"/prepare.dump", "/settle.dump", "/final.dump", "/collapse_nout.csv",
                              "/settle.contacts.dump"};

RunOptions opts(const std::string& name) {
  RunOptions o;
  o.out_dir = fresh_dir(name);
  o.threads = 1;
  return o;
}

void expect_same_run(const std::string& ref, const std::string& dir, const std::string& what) {
  for (const char* f : kFiles) {
    const std::string a = slurp(ref + f);
    ASSERT_FALSE(a.empty()) << f;
    EXPECT_EQ(a, slurp(dir + f)) << f << ": " << what;
  }
  EXPECT_EQ(thermo_physics(ref), thermo_physics(dir)) << "thermo.csv: " << what;
}

/// The uninterrupted run, in a directory of the test's own (CTest runs the tests in parallel).
std::string reference_run() {
  static const std::string dir = [] {
    const RunOptions o =
        opts(std::string("job_reference_") + ::testing::UnitTest::GetInstance()->current_test_info()->name());
    run_job(tiny(), o);
    return o.out_dir;
  }();
  return dir;
}

}  // namespace

// Steps in uneven pieces (one ends on a stage's last step), then the rest: the same files.
TEST(Job, PiecesEqualOneRun) {
  const RunOptions o = opts("job_pieces");
  auto job = Job::fresh(tiny(), o);
  EXPECT_EQ(job->stage(), "prepare");
  EXPECT_EQ(job->simulation(), nullptr);
  job->run(0);  // nothing at all
  EXPECT_EQ(job->stage(), "prepare");
  job->run(1);  // prepare runs whole, then one settle step
  EXPECT_EQ(job->stage(), "settle");
  EXPECT_EQ(job->stage_step(), 1);
  EXPECT_EQ(job->simulation()->state().step, 1);
  job->run(2499);
  EXPECT_EQ(job->stage_step(), 2500);
  EXPECT_TRUE(fs::exists(o.out_dir + "/checkpoint.bin"));  // a pause leaves a checkpoint
  job->run(3500);  // settle's t_max = 60 is 6000 steps: the budget ends on its last step
  EXPECT_EQ(job->stage(), "collapse");
  EXPECT_EQ(job->stage_step(), 0);
  const nlohmann::json s = job->run();
  EXPECT_TRUE(job->finished());
  EXPECT_EQ(s.value("status", ""), "done");
  EXPECT_EQ(job->stage(), "");
  expect_same_run(reference_run(), o.out_dir, "run in pieces 1, 2499, 3500, rest");
}

// until_stage stops after that stage; a pause continues from the CLI's --resume as well.
TEST(Job, OneStageAtATimeAndResumeAfterAPause) {
  const RunOptions o = opts("job_stages");
  {
    auto job = Job::fresh(tiny(), o);
    job->run(-1, "settle");
    EXPECT_EQ(job->stage(), "collapse");
    ASSERT_EQ(job->summary()["stages"].size(), 2u);
    EXPECT_EQ(job->summary()["stages"][1].value("name", ""), "settle");
    EXPECT_THROW(job->run(-1, "prepare"), InputError);  // already behind us
    job->run(700);  // into the collapse, then the Job ends: its lock goes with it
  }
  const nlohmann::json s = resume_job(o.out_dir, o);
  EXPECT_EQ(s.value("status", ""), "done");
  expect_same_run(reference_run(), o.out_dir, "one stage, 700 collapse steps, then --resume");
}

// The callback: one call per thermo row of the time-stepping stages and one per stage end;
// false stops the run with a checkpoint, and run() goes on bitwise afterwards.
TEST(Job, ProgressCallbackSeesTheRunAndCanStopIt) {
  RunOptions o = opts("job_callback");
  std::vector<ProgressInfo> seen;
  bool stop_once = true;
  o.on_progress = [&](const ProgressInfo& p) {
    seen.push_back(p);
    if (stop_once && p.stage == "settle" && p.stage_time >= 30.0 - 1e-9) {
      stop_once = false;
      return false;
    }
    return true;
  };
  auto job = Job::fresh(tiny(), o);
  EXPECT_THROW(job->run(), Interrupted);
  EXPECT_EQ(job->stage(), "settle");
  EXPECT_EQ(job->stage_step(), 3000);  // the thermo row at t = 30 (thermo_interval = 2)
  EXPECT_TRUE(fs::exists(o.out_dir + "/checkpoint.bin"));
  job->run();
  EXPECT_TRUE(job->finished());
  expect_same_run(reference_run(), o.out_dir, "stopped by the callback at settle t = 30, continued");
  // prepare's end; settle: rows at t = 2 .. 60 (30 rows) and its end; collapse: 20 rows and its end.
  int prepare_end = 0, settle_rows = 0, settle_end = 0, collapse_rows = 0, collapse_end = 0;
  for (const ProgressInfo& p : seen) {
    EXPECT_EQ(p.stages, 3);
    if (p.stage == "prepare") prepare_end += p.stage_done;
    if (p.stage == "settle") (p.stage_done ? settle_end : settle_rows) += 1;
    if (p.stage == "collapse") (p.stage_done ? collapse_end : collapse_rows) += 1;
    EXPECT_GE(p.ke_per_rod, 0.0);
  }
  EXPECT_EQ(prepare_end, 1);
  EXPECT_EQ(settle_end, 1);
  EXPECT_EQ(collapse_end, 1);
  EXPECT_EQ(settle_rows, 30);
  EXPECT_EQ(collapse_rows, 20);
  EXPECT_DOUBLE_EQ(seen.back().stage_time, 40.0);
  EXPECT_DOUBLE_EQ(seen.back().t_max, 40.0);
}

// Every name run.stages accepts is a stage object of the runner's table.
TEST(Job, EveryAllowedStageIsAStageObject) {
  const std::vector<std::string> names = stage_names();
  EXPECT_EQ(names, allowed_stages());
  EXPECT_EQ(names.size(), 6u);
}

namespace {
/// tiny.toml whose settle ends at rest at t = 10 (step 1000, a thermo row): a loose rest test
/// (every rod "quiet") held for rest_window = 9 from the first check at t = 1.
RunConfig rest_ends_settle() {
  RunConfig c = tiny();
  c.settle.rest.ke = 1e3;
  c.settle.rest.speed = 1e3;
  c.settle.rest.window = 9;
  return c;
}
}  // namespace

// A stop asked for at the very step that ends a stage (here by rest) waits for the stage's end:
// stopping there and going on gives the uninterrupted run's files, whether the callback, a
// signal (request_stop_after_steps) or the end-of-stage callback asks; a stop asked at the last
// stage's end is moot, the run finishes.
TEST(Job, AStopAtAStagesLastStepWaitsForItsEnd) {
  RunOptions ref = opts("job_rest_reference");
  const nlohmann::json s0 = run_job(rest_ends_settle(), ref);
  ASSERT_EQ(s0["stages"][1].value("stop", ""), "rest");
  ASSERT_EQ(s0["stages"][1]["steps"].get<std::int64_t>(), 1000);

  RunOptions a = opts("job_rest_callback");
  a.on_progress = [](const ProgressInfo& p) {
    return !(p.stage == "settle" && !p.stage_done && p.stage_time >= 10 - 1e-9);
  };
  auto job = Job::fresh(rest_ends_settle(), a);
  EXPECT_THROW(job->run(), Interrupted);
  EXPECT_EQ(job->stage(), "collapse");  // settle ended (at rest) before the stop
  EXPECT_EQ(job->stage_step(), 0);
  EXPECT_EQ(job->summary()["stages"][1].value("stop", ""), "rest");
  job->set_progress({});
  job->run();
  job.reset();
  expect_same_run(ref.out_dir, a.out_dir, "a callback stop at settle's last step");

  RunOptions b = opts("job_rest_signal");
  request_stop_after_steps(1000);
  EXPECT_THROW(run_job(rest_ends_settle(), b), Interrupted);
  request_stop_after_steps(-1);
  resume_job(b.out_dir, b);
  expect_same_run(ref.out_dir, b.out_dir, "a signal at settle's last step, resumed");

  RunOptions c = opts("job_rest_stage_done");
  c.on_progress = [](const ProgressInfo& p) { return !p.stage_done; };  // stop at every stage's end
  auto j2 = Job::fresh(rest_ends_settle(), c);
  EXPECT_THROW(j2->run(), Interrupted);  // after prepare
  EXPECT_EQ(j2->stage(), "settle");
  EXPECT_THROW(j2->run(), Interrupted);  // after settle
  EXPECT_EQ(j2->stage(), "collapse");
  EXPECT_EQ(j2->run().value("status", ""), "done");  // after the last: nothing left to stop
  EXPECT_TRUE(j2->finished());
  j2.reset();
  expect_same_run(ref.out_dir, c.out_dir, "stopped at each stage's end");
}
