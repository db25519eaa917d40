// Validation part 3b: the time step of the l = 40 columns (docs/timestep.md, "l = 40 at
// dt = 0.02"). The reduced fig2 job (examples/reduced/fig2_l40_mu0.1.toml at phi0 = 0.08: 2000
// rods of l = 40, a = 1, mu = 0.1: the column stands) and the reduced fig3 job
// (examples/reduced/fig3_l40_mu0.04.toml, the same at mu = 0.04: the column collapses) run the
// whole workflow (prepare, settle, collapse) through the stage runner at the default dt = 0.01
// and at 2 dt = 0.02 and 3 dt = 0.03, for three seeds. The settled packing fractions,
// f = N_out/N and the run-out after the collapse must change by less than their statistical
// error: then the paper's Figs. 2 and 3 may run at dt = 0.02 (the examples: half the steps) or
// 0.03. (At 0.04 the collapsing column's run-out grows by 4 d, 7 combined sem: docs/timestep.md.)
// The CI tier runs the short form, val_timestep_l40_short.cpp (scripts/test.sh --full runs this).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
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

using namespace rodpile;
using namespace rodpile::validation;

namespace {

constexpr int kN = 2000;

struct Outcome {
  double phi = 0, phi_bulk = 0;  ///< settled packing fraction, overall and in the central slab
  double f = 0;                  ///< N_out / N at the end of the collapse
  double runout = 0;             ///< run-out of the foot [d]
};

/// A shipped reduced job at phi0 = 0.08, the density of docs/timestep.md's measurements (made when
/// the prepare of that time jammed at 0.1; the compress protocol no longer does),
/// settled for at most 1500 tau (the fall takes ~430 tau) and collapsed for `collapse` tau,
/// without frames. The blow-up guard is that of the full-size examples (their falls make transient
/// overlaps beyond d/2).
Outcome run(const std::string& job, std::uint64_t seed, double dt, double collapse) {
  const RunConfig cfg = parse_config_file(
      rodpile::testing::source_dir() + "/examples/reduced/" + job,
      {"run.seed=" + std::to_string(seed), "system.phi0=0.08", "settle.t_max=1500",
       "collapse.t_max=" + std::to_string(collapse), "collapse.until_rest=false", "collapse.nout_interval=0",
       "integration.dt=" + std::to_string(dt), "integration.max_overlap=0.99", "output.dump_interval=0",
       "output.contacts=false", "output.checkpoint_interval=0", "output.progress=\"off\""});
  RunOptions opt;
  opt.out_dir = (std::filesystem::temp_directory_path() /
                 ("rodpile_val_dt_" + job + "_" + std::to_string(seed) + "_" + std::to_string(dt)))
                    .string();  // one per test and run: ctest -j 2 runs the two tests side by side
  std::filesystem::remove_all(opt.out_dir);
  const nlohmann::json s = run_job(cfg, opt);
  std::filesystem::remove_all(opt.out_dir);
  const auto& settle = s["stages"][1];
  const auto& collapse_stage = s["stages"][2];
  return {settle["phi_settled"].get<double>(), settle["phi_bulk"].get<double>(),
          collapse_stage["f"].get<double>(), collapse_stage["runout"].get<double>()};
}

/// The default time step and the larger ones under test.
constexpr double kDt[] = {0.01, 0.02, 0.03};
constexpr int kNumDt = 3;

/// Three seeds at each of kDt; every observable's mean at 0.02 and at 0.03 must agree with its
/// mean at 0.01 within 2 combined sem plus a floor (1e-3 for phi; 20 rods of 2000 for f; one
/// diameter for the run-out), as in val_timestep_slow. Returns the mean f at dt = 0.01.
double compare_time_steps(const std::string& job, double collapse) {
  std::vector<double> phi[kNumDt], bulk[kNumDt], f[kNumDt], runout[kNumDt];
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (int k = 0; k < kNumDt; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      const Outcome o = run(job, seed, kDt[k], collapse);
      const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::cout << "[dt " << job << "] seed " << seed << " dt " << kDt[k] << ": phi " << o.phi << " bulk "
                << o.phi_bulk << " f " << o.f << " runout " << o.runout << " | " << sec << " s\n";
      phi[k].push_back(o.phi);
      bulk[k].push_back(o.phi_bulk);
      f[k].push_back(o.f);
      runout[k].push_back(o.runout);
    }
  }
  for (const auto& [name, x, floor] : {std::tuple{"phi", phi, 1e-3}, std::tuple{"phi_bulk", bulk, 1e-3},
                                       std::tuple{"f", f, 20.0 / kN}, std::tuple{"runout", runout, 1.0}}) {
    const Stats a = stats(x[0]);
    for (int k = 1; k < kNumDt; ++k) {
      const Stats b = stats(x[k]);
      const double err = combined_sem(a, b);
      std::cout << "[dt " << job << "] " << name << ": dt 0.01 " << a.mean << " +- " << a.sem << ", dt "
                << kDt[k] << " " << b.mean << " +- " << b.sem << ", change " << b.mean - a.mean
                << " (combined sem " << err << ")\n";
      EXPECT_LT(std::fabs(a.mean - b.mean), 2.0 * err + floor) << name << " at dt " << kDt[k];
    }
  }
  return stats(f[0]).mean;
}

}  // namespace

// Fig. 2: the standing column, collapsed for 600 tau (f(t) levels off after ~500 tau).
TEST(TimeStep, PaperCaseL40ConvergedAtTwoAndThreeTimesTheDefaultDt) {
  EXPECT_GT(compare_time_steps("fig2_l40_mu0.1.toml", 600.0), 0.02)
      << "some rods must leave the box for f to test anything";
}

// Fig. 3: the column that collapses, for 1000 tau, so that the comparison covers the flow itself.
// With the inflate prepare of docs/results.md f passed 0.3 by then (0.375 at dt = 0.01); the
// compress prepare's columns, at the same phi0 = 0.08, flow less: f = 0.19 at t = 1000 (3 seeds,
// 2026-12-21, docs/validation.md section 5). f > 0.1 still means some 200 rods have flowed out.
TEST(TimeStep, CollapsingColumnL40Mu004ConvergedAtTwoAndThreeTimesTheDefaultDt) {
  EXPECT_GT(compare_time_steps("fig3_l40_mu0.04.toml", 1000.0), 0.1) << "the column must flow (f > 0.1)";
}
