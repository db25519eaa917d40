// The run-directory layer (src/run/run_dir.hpp): one summary reader rule for every reader, a
// run's status from its files, the CSV logs read by their header.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "config/config.hpp"
#include "engine/simulation.hpp"
#include "io/dir_lock.hpp"
#include "io/dump.hpp"
#include "protocol/runner.hpp"
#include "run/run_dir.hpp"
#include "sweep/aggregate.hpp"
#include "test_helpers.hpp"

using namespace rodpile;
namespace fs = std::filesystem;
using namespace rodpile::testing;
using nlohmann::json;

// The rule: the last entry of that name that finished; failed entries and other names are skipped.
TEST(RunDir, FindStageTakesTheLastFinishedEntry) {
  const json s = {{"stages",
                   {{{"name", "settle"}, {"status", "done"}, {"compaction", 0.1}},
                    {{"name", "dynamics"}, {"status", "done"}},
                    {{"name", "settle"}, {"status", "done"}, {"compaction", 0.2}},
                    {{"name", "settle"}, {"status", "failed"}, {"compaction", 0.3}}}}};
  const json* st = rundir::find_stage(s, "settle");
  ASSERT_NE(st, nullptr);
  EXPECT_DOUBLE_EQ((*st)["compaction"].get<double>(), 0.2);
  EXPECT_EQ(rundir::find_stage(s, "collapse"), nullptr);
  EXPECT_EQ(rundir::find_stage(json::object(), "settle"), nullptr);
  EXPECT_EQ(rundir::find_stage(json{{"stages", 3}}, "settle"), nullptr);
  EXPECT_DOUBLE_EQ(rundir::stage_number(s, "settle", "compaction"), 0.2);
  EXPECT_TRUE(std::isnan(rundir::stage_number(s, "dynamics", "compaction")));
}

// A run that repeats a stage name: the summary lists both, the stage dump holds the last one's
// end, and the sweep's reader takes that one (app/analyze.cpp reads through the same rule).
TEST(RunDir, ARunThatRepeatsAStageIsReadAtItsLastEntry) {
  RunConfig cfg = tiny();
  cfg.run.stages = {"prepare", "settle", "dynamics", "settle", "collapse"};
  cfg.settle.t_max = 20;
  cfg.dynamics.t_max = 10;
  cfg.collapse.t_max = 10;
  RunOptions o;
  o.out_dir = fresh_dir("rundir_repeat");
  const json s = run_job(cfg, o);
  int settles = 0;
  for (const auto& x : s["stages"]) settles += x.value("name", "") == "settle";
  EXPECT_EQ(settles, 2);
  const json* last = rundir::find_stage(s, "settle");
  ASSERT_NE(last, nullptr);
  EXPECT_EQ(last, &s["stages"][3]);
  const State settled = io::read_dump(o.out_dir + "/" + rundir::stage_dump("settle"));
  EXPECT_NEAR(settled.time, (*last)["end_time"].get<double>(), 1e-9);
  EXPECT_GT(settled.time, s["stages"][1]["end_time"].get<double>() + 5.0);
  const sweep::RunRecord r = sweep::record_from_summary(rundir::read_summary(o.out_dir), "repeat");
  EXPECT_DOUBLE_EQ(r.compaction, (*last)["compaction"].get<double>());
  EXPECT_NE(r.compaction, s["stages"][1]["compaction"].get<double>());
}

TEST(RunDir, StatusFromTheFilesAlone) {
  using rundir::Status;
  const std::string d = fresh_dir("rundir_status");
  EXPECT_EQ(rundir::status(d), Status::Missing);
  fs::create_directories(d);
  EXPECT_EQ(rundir::status(d), Status::Empty);
  {
    io::DirLock lock(d, "run directory", "a test");  // held by this live process
    EXPECT_EQ(rundir::status(d), Status::Running);
  }
  EXPECT_EQ(rundir::status(d), Status::Empty);
  spit(d + "/summary.json", R"({"status": "failed", "stages": []})");
  EXPECT_EQ(rundir::status(d), Status::Failed);
  spit(d + "/summary.json", R"({"stages": []})");
  EXPECT_EQ(rundir::status(d), Status::Stopped);
  spit(d + "/checkpoint.bin", "x");
  EXPECT_EQ(rundir::status(d), Status::Resumable);
  spit(d + "/summary.json", R"({"status": "done", "stages": []})");
  EXPECT_EQ(rundir::status(d), Status::Done);
  spit(d + "/summary.json", "{not json");
  EXPECT_EQ(rundir::status(d), Status::Resumable);  // a damaged summary counts as unfinished
  EXPECT_THROW(rundir::read_summary(d), InputError);
  EXPECT_STREQ(rundir::status_name(Status::Resumable), "resumable");
}

// A run's thermo.csv has the schema's columns; a torn row is refused with its line.
TEST(RunDir, CsvLogsAreReadByTheirHeader) {
  RunOptions o;
  o.out_dir = fresh_dir("rundir_csv");
  run_job(tiny(), o);
  const rundir::CsvTable t = rundir::read_csv(o.out_dir + "/" + rundir::kThermo);
  std::string header;
  for (const auto& c : t.columns) header += (header.empty() ? "" : ",") + c;
  EXPECT_EQ(header + "\n", rundir::kThermoHeader);
  ASSERT_GT(t.rows.size(), 10u);
  EXPECT_EQ(t.rows.front()[t.column("stage")], "settle");
  EXPECT_THROW(t.column("no_such_column"), InputError);
  const rundir::CsvTable n = rundir::read_csv(o.out_dir + "/" + rundir::kNout);
  EXPECT_EQ(n.columns.size(), 5u);
  const std::string bad = o.out_dir + "/bad.csv";
  spit(bad, "a,b\n1,2\n3\n");
  try {
    rundir::read_csv(bad);
    FAIL() << "a torn row was read";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("bad.csv:3"), std::string::npos) << e.what();
  }
  const auto frames = rundir::list_frames(o.out_dir);
  ASSERT_FALSE(frames.empty());
  for (std::size_t k = 1; k < frames.size(); ++k) EXPECT_LT(frames[k - 1].step, frames[k].step);
  EXPECT_EQ(frames.front().dump.filename().string(),
            fs::path(rundir::frame_file(frames.front().step, false)).filename().string());
}
