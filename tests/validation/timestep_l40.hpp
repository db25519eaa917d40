#pragma once
// The time step of the l = 40 columns (docs/timestep.md, "l = 40 at dt = 0.02"), shared by the CI
// tier's short form (val_timestep_l40_short.cpp) and the long form (val_timestep_l40_slow.cpp). A
// shipped reduced job (examples/reduced/fig2_l40_mu0.1.toml: the column stands;
// examples/reduced/fig3_l40_mu0.04.toml: it collapses) runs the whole workflow (prepare, settle,
// collapse) through the stage runner at the default dt = 0.01 and at larger steps, for several
// seeds. The settled packing fractions, f = N_out/N and the run-out after the collapse must change
// by less than their statistical error.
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

struct L40Case {
  std::string job;                            ///< file name under examples/reduced/
  std::vector<std::string> overrides;         ///< extra --set of this case (rods, aspect, ...)
  int n = 2000;                               ///< rods (for the floor of f)
  double t_settle = 1500.0;                   ///< settle.t_max [tau]
  double t_collapse = 600.0;                  ///< collapse.t_max [tau]
  std::vector<double> dts{0.01, 0.02, 0.03};  ///< the first is the reference [tau]
  std::vector<std::uint64_t> seeds{1, 2, 3};
  int threads = 2;
};

struct L40Outcome {
  double phi = 0, phi_bulk = 0;  ///< settled packing fraction, overall and in the central slab
  double f = 0;                  ///< N_out / N at the end of the collapse
  double runout = 0;             ///< run-out of the foot [d]
};

/// The case's job at phi0 = 0.08 (phi0 = 0.1 jams in the prepare, docs/results.md), settled for
/// at most t_settle and collapsed for t_collapse, without frames. The blow-up guard is that of the
/// full-size examples (their falls make transient overlaps beyond d/2).
inline L40Outcome run_l40(const L40Case& c, std::uint64_t seed, double dt) {
  std::vector<std::string> sets{"run.seed=" + std::to_string(seed),
                                "run.threads=" + std::to_string(c.threads),
                                "system.phi0=0.08",
                                "settle.t_max=" + std::to_string(c.t_settle),
                                "collapse.t_max=" + std::to_string(c.t_collapse),
                                "collapse.until_rest=false",
                                "collapse.nout_interval=0",
                                "integration.dt=" + std::to_string(dt),
                                "integration.max_overlap=0.99",
                                "output.dump_interval=0",
                                "output.contacts=false",
                                "output.checkpoint_interval=0",
                                "output.progress=\"off\""};
  sets.insert(sets.end(), c.overrides.begin(), c.overrides.end());
  const RunConfig cfg = parse_config_file(testing::source_dir() + "/examples/reduced/" + c.job, sets);
  RunOptions opt;
  opt.out_dir =
      (std::filesystem::temp_directory_path() / ("rodpile_val_dt_" + c.job + "_" + std::to_string(c.n) + "_" +
                                                 std::to_string(seed) + "_" + std::to_string(dt)))
          .string();  // one per test and run: ctest -j 2 runs tests side by side
  std::filesystem::remove_all(opt.out_dir);
  const nlohmann::json s = run_job(cfg, opt);
  std::filesystem::remove_all(opt.out_dir);
  const auto& settle = s["stages"][1];
  const auto& collapse_stage = s["stages"][2];
  return {settle["phi_settled"].get<double>(), settle["phi_bulk"].get<double>(),
          collapse_stage["f"].get<double>(), collapse_stage["runout"].get<double>()};
}

/// Every seed at each of c.dts; every observable's mean at each larger step must agree with its
/// mean at the first within 2 combined sem plus a floor (1e-3 for phi; 1 % of the rods for f; one
/// diameter for the run-out). Returns the mean f at the reference step.
inline double compare_l40_time_steps(const L40Case& c) {
  const std::size_t nd = c.dts.size();
  std::vector<std::vector<double>> phi(nd), bulk(nd), f(nd), runout(nd);
  for (std::uint64_t seed : c.seeds) {
    for (std::size_t k = 0; k < nd; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      const L40Outcome o = run_l40(c, seed, c.dts[k]);
      const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      std::cout << "[dt " << c.job << " N " << c.n << "] seed " << seed << " dt " << c.dts[k] << ": phi "
                << o.phi << " bulk " << o.phi_bulk << " f " << o.f << " runout " << o.runout << " | " << sec
                << " s\n";
      phi[k].push_back(o.phi);
      bulk[k].push_back(o.phi_bulk);
      f[k].push_back(o.f);
      runout[k].push_back(o.runout);
    }
  }
  for (const auto& [name, x, floor] : {std::tuple{"phi", &phi, 1e-3}, std::tuple{"phi_bulk", &bulk, 1e-3},
                                       std::tuple{"f", &f, 0.01}, std::tuple{"runout", &runout, 1.0}}) {
    const Stats a = stats((*x)[0]);
    for (std::size_t k = 1; k < nd; ++k) {
      const Stats b = stats((*x)[k]);
      const double err = combined_sem(a, b);
      std::cout << "[dt " << c.job << " N " << c.n << "] " << name << ": dt " << c.dts[0] << " " << a.mean
                << " +- " << a.sem << ", dt " << c.dts[k] << " " << b.mean << " +- " << b.sem << ", change "
                << b.mean - a.mean << " (combined sem " << err << ")\n";
      EXPECT_LT(std::fabs(a.mean - b.mean), 2.0 * err + floor) << name << " at dt " << c.dts[k];
    }
  }
  return stats(f[0]).mean;
}

}  // namespace rodpile::validation
