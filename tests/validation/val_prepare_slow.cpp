// The prepare stage at the paper's size (issue 31): every phi0 of Table 1 that lies below the
// compress protocol's jamming density (all but l = 10 at 0.42; 0.23 is between 0.22 and 0.24),
// N = 18432, a = 3, through the runner as a user runs it.
// The prepared state (prepare.dump) is checked independently: the largest overlap by the cell-grid
// gap search (tests/test_prepare.cpp checks it against brute force), isotropy within 3 standard
// errors, and the work: FIRE steps at most 1.5 x those measured when the test was written (the
// wall time, against the 10-minute budget, is printed, not asserted: it depends on the
// machine's load, 535-868 s for l = 10 at 0.41 in two --full runs). --full tier.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "analysis/orientation.hpp"
#include "config/config.hpp"
#include "io/dump.hpp"
#include "protocol/prepare.hpp"
#include "protocol/runner.hpp"

using namespace rodpile;

namespace {

void prepare_at(double l, double phi0, double fire_steps_measured) {
  std::ostringstream toml;
  toml << "[run]\nname = \"prep\"\nthreads = 2\nstages = [\"prepare\"]\n[system]\nlength = " << l
       << "\nphi0 = " << phi0 << "\nrods = 18432\naspect = 3.0\n[output]\nprogress = \"off\"\n";
  const RunConfig cfg = parse_config_string(toml.str(), "val_prepare_slow");
  RunOptions o;
  o.out_dir = (std::filesystem::temp_directory_path() /
               ("rodpile_val_prepare_" + std::to_string(l) + "_" + std::to_string(phi0)))
                  .string();
  std::filesystem::remove_all(o.out_dir);
  const auto t0 = std::chrono::steady_clock::now();
  const nlohmann::json s = run_job(cfg, o);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const auto& prep = s["stages"][0];
  const State st = io::read_dump(o.out_dir + "/prepare.dump");
  const double gap = smallest_gap(st);
  const analysis::OrientationStats os = analysis::orientation_stats(st, 10);
  std::printf(
      "[prepare] l = %g, phi0 = %g, N = 18432: %.1f s, %lld FIRE steps, stop %s, largest overlap %.3g "
      "(dump: %.3g), 1 - 3<cos^2> = %.4f +- %.4f, S = %.4f\n",
      l, phi0, wall, static_cast<long long>(prep["minimizer_steps"].get<std::int64_t>()),
      prep["stop"].get<std::string>().c_str(), prep["max_overlap"].get<double>(), -gap, os.order_parameter(),
      os.order_parameter_error(), prep["orientation"]["nematic_S"].get<double>());
  EXPECT_EQ(prep["stop"], "overlap");
  EXPECT_TRUE(prep["overlaps_removed"].get<bool>());
  EXPECT_GE(gap, -1e-3 - 1e-9);  // the dump's 17 digits: the same state to rounding
  EXPECT_LT(std::fabs(os.order_parameter()), 3 * os.order_parameter_error());
  // An isotropic sample of N axes has S of order 1/sqrt(N) = 0.0074; nematic order would be 0.1+.
  EXPECT_LT(prep["orientation"]["nematic_S"].get<double>(), 4.0 / std::sqrt(18432.0));
  EXPECT_LE(prep["minimizer_steps"].get<double>(), 1.5 * fire_steps_measured);
  std::filesystem::remove_all(o.out_dir);
}

}  // namespace

TEST(PrepareFullSize, L40AtPhi0_10) { prepare_at(40.0, 0.10, 5165); }
TEST(PrepareFullSize, L40AtPhi0_09) { prepare_at(40.0, 0.09, 4347); }
TEST(PrepareFullSize, L40AtPhi0_08) { prepare_at(40.0, 0.08, 3584); }
TEST(PrepareFullSize, L20AtPhi0_24) { prepare_at(20.0, 0.24, 11968); }
TEST(PrepareFullSize, L20AtPhi0_22) { prepare_at(20.0, 0.22, 6683); }
// The paper's lower l = 10 value, within about 1 % of this protocol's jamming density (0.42 is above).
TEST(PrepareFullSize, L10AtPhi0_41) { prepare_at(10.0, 0.41, 25770); }
