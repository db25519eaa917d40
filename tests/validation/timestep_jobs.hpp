#pragma once
// Time-step convergence of whole workflows (prepare, settle, collapse through the stage runner, as
// a user runs them): a job run for three seeds at the default dt and at larger steps, and each
// observable's mean compared within twice the combined standard error plus a floor. Shared by
// val_timestep_l40_slow.cpp (the l = 40 columns) and val_timestep_scan_slow.cpp (the scan's
// corners).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <iostream>
#include <nlohmann/json.hpp>
#include <string>
#include <tuple>
#include <vector>

#include "config/config.hpp"
#include "protocol/runner.hpp"
#include "settle_stats.hpp"
#include "test_paths.hpp"

namespace rodpile::validation {

struct JobOutcome {
  double phi = 0, phi_bulk = 0;  ///< settled packing fraction, overall and in the central slab
  double f = 0;                  ///< N_out / N at the end of the collapse
  double runout = 0;             ///< run-out of the foot [d]
};

/// A job: a shipped config (path under the source tree) with its overrides, and a tag that names
/// its run directories and output lines.
struct TimeStepJob {
  std::string tag, config;
  std::vector<std::string> sets;
  int rods = 0;  ///< N, for the floor on f (20 rods)
};

/// The job at one seed and time step, collapsed for `collapse` tau without frames or checkpoints.
inline JobOutcome run_job_at(const TimeStepJob& job, std::uint64_t seed, double dt, double collapse) {
  std::vector<std::string> sets = job.sets;
  for (const std::string& s :
       {"run.seed=" + std::to_string(seed), "collapse.t_max=" + std::to_string(collapse),
        std::string("collapse.until_rest=false"), std::string("collapse.nout_interval=0"),
        "integration.dt=" + std::to_string(dt), std::string("output.dump_interval=0"),
        std::string("output.contacts=false"), std::string("output.checkpoint_interval=0"),
        std::string("output.progress=\"off\"")})
    sets.push_back(s);
  const RunConfig cfg = parse_config_file(rodpile::testing::source_dir() + "/" + job.config, sets);
  RunOptions opt;
  opt.out_dir = (std::filesystem::temp_directory_path() /
                 ("rodpile_val_dt_" + job.tag + "_" + std::to_string(seed) + "_" + std::to_string(dt)))
                    .string();  // one per test and run: ctest -j 2 runs the tests side by side
  std::filesystem::remove_all(opt.out_dir);
  const nlohmann::json s = run_job(cfg, opt);
  std::filesystem::remove_all(opt.out_dir);
  const auto& settle = s["stages"][1];
  const auto& collapse_stage = s["stages"][2];
  return {settle["phi_settled"].get<double>(), settle["phi_bulk"].get<double>(),
          collapse_stage["f"].get<double>(), collapse_stage["runout"].get<double>()};
}

/// Seeds 1-3 at each of `dts` (the first is the reference); every observable's mean at the others
/// must agree with the reference's within 2 combined sem plus a floor (1e-3 for phi; 20 rods for
/// f; one diameter for the run-out), as in val_timestep_slow. Returns the mean f at dts[0].
inline double compare_time_steps(const TimeStepJob& job, const std::vector<double>& dts, double collapse) {
  const std::size_t nd = dts.size();
  std::vector<std::vector<double>> phi(nd), bulk(nd), f(nd), runout(nd);
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (std::size_t k = 0; k < nd; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      const JobOutcome o = run_job_at(job, seed, dts[k], collapse);
      const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::cout << "[dt " << job.tag << "] seed " << seed << " dt " << dts[k] << ": phi " << o.phi << " bulk "
                << o.phi_bulk << " f " << o.f << " runout " << o.runout << " | " << sec << " s" << std::endl;
      phi[k].push_back(o.phi);
      bulk[k].push_back(o.phi_bulk);
      f[k].push_back(o.f);
      runout[k].push_back(o.runout);
    }
  }
  for (const auto& [name, x, floor] :
       {std::tuple{"phi", &phi, 1e-3}, std::tuple{"phi_bulk", &bulk, 1e-3},
        std::tuple{"f", &f, 20.0 / job.rods}, std::tuple{"runout", &runout, 1.0}}) {
    const Stats a = stats((*x)[0]);
    for (std::size_t k = 1; k < nd; ++k) {
      const Stats b = stats((*x)[k]);
      const double err = combined_sem(a, b);
      // The same seed at both steps starts from the same prepared state: the paired difference
      // is the sharper measure of a bias (docs/timestep.md reports it; the test asserts the
      // unpaired criterion, as the l = 40 and l = 5 tests do).
      std::vector<double> paired;
      for (std::size_t i = 0; i < (*x)[0].size(); ++i) paired.push_back((*x)[k][i] - (*x)[0][i]);
      const Stats p = stats(paired);
      std::cout << "[dt " << job.tag << "] " << name << ": dt " << dts[0] << " " << a.mean << " +- " << a.sem
                << ", dt " << dts[k] << " " << b.mean << " +- " << b.sem << ", change " << b.mean - a.mean
                << " (combined sem " << err << "; paired " << p.mean << " +- " << p.sem << ")" << std::endl;
      EXPECT_LT(std::fabs(a.mean - b.mean), 2.0 * err + floor)
          << job.tag << ": " << name << " at dt " << dts[k];
    }
  }
  return stats(f[0]).mean;
}

}  // namespace rodpile::validation
