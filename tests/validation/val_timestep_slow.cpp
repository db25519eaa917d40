// Validation part 3: time-step convergence of a settle and a collapse (docs/timestep.md). 300 rods
// of length l = 5 fall under gravity onto the paper's floor (mu = 0.1 between rods, all other
// parameters the defaults of docs/model.md), at the default dt = 0.01 and at dt/2, for three seeds;
// then the y walls go for 400 tau. The settled packing fraction (analysis::packing_fraction) and
// f = N_out/N (analysis::count_outside) must change by less than their statistical error.
// scripts/test.sh --full runs this; the CI tier runs the short form, val_timestep_short.cpp.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>

#include "analysis/outside.hpp"
#include "analysis/packing.hpp"
#include "engine/simulation.hpp"
#include "protocol/generate.hpp"
#include "settle_stats.hpp"

using namespace rodpile;
using namespace rodpile::validation;

namespace {

constexpr int kN = 300;
constexpr double kLength = 5.0;
constexpr double kL = 13.0;          // Lx = Ly >= 2 (l + d + skin) = 12.8
constexpr double kPhi0 = 0.2;        // random start
constexpr double kTime = 800.0;      // settling time [tau]; the free fall from the top takes ~250 tau
constexpr double kCollapse = 400.0;  // collapse time after the y walls go [tau]

struct Settled {
  analysis::PackingFraction pf;
  double max_speed = 0;
  double f = 0;  ///< N_out / N after kCollapse without the y walls
};

State prepared(std::uint64_t seed, double& floor_z) {
  const RodShape s = RodShape::uniform(1.0, kLength, 1.0);
  const double lz = kN * s.volume() / (kL * kL * kPhi0);
  EngineOptions opt;
  opt.threads = 1;
  Simulation sim(random_rods(kN, kL, kL, lz, s, seed), ForceField{}, opt);
  // Forces to 1e-6 (max_overlap = 0: the overlap criterion only ends it with no contact left), the
  // start of docs/timestep.md's measurements, made when FIRE needed both criteria; the default
  // first-of rule stops at overlaps <= 1e-3 and gives other states (seed 101 then still had a
  // rod at 0.015 d/tau when the settle ended).
  MinimizeParams mp;
  mp.max_overlap = 0.0;
  EXPECT_TRUE(sim.minimize(mp).converged);
  State st = sim.state();
  st.box.periodic[2] = false;
  for (auto& im : st.image) im[2] = 0;
  floor_z = lowest_surface_z(st);
  return st;
}

Settled settle(const State& st, double floor_z, double dt) {
  ForceField ff;
  ff.pair.mu = 0.1;
  ff.floor_enabled = true;
  ff.floor_z = floor_z;
  ff.gravity = {0, 0, -1e-3};
  EngineOptions opt;
  opt.dt = dt;
  opt.threads = 1;
  Simulation sim(st, ff, opt);
  sim.run(static_cast<std::int64_t>(std::lround(kTime / dt)));
  Settled out{analysis::packing_fraction(sim.state(), floor_z), sim.thermo().max_speed};
  // The collapse as in the protocol: y opened, rods counted outside the settled box's y range.
  const double y_lo = sim.state().box.lo.y, y_hi = sim.state().box.hi.y;
  sim.open_axis(1);
  sim.run(static_cast<std::int64_t>(std::lround(kCollapse / dt)));
  out.f = analysis::count_outside(sim.state(), y_lo, y_hi).f;
  return out;
}

}  // namespace

TEST(TimeStep, SettledPackingAndCollapseConvergedAtDefaultDt) {
  const double dt = 0.01;
  std::vector<double> phi1, phi2, bulk1, bulk2, f1, f2;
  for (std::uint64_t seed : {101u, 102u, 103u}) {
    double floor_z = 0;
    const State st = prepared(seed, floor_z);
    const auto t0 = std::chrono::steady_clock::now();
    const Settled a = settle(st, floor_z, dt);
    const Settled b = settle(st, floor_z, 0.5 * dt);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "[dt] seed " << seed << ": dt " << dt << " phi " << a.pf.phi << " bulk " << a.pf.phi_bulk
              << " | dt/2 phi " << b.pf.phi << " bulk " << b.pf.phi_bulk << " | max speed " << a.max_speed
              << ", " << b.max_speed << " | f " << a.f << ", " << b.f << " | " << sec << " s\n";
    EXPECT_LT(a.max_speed, 5e-3) << "not settled";
    EXPECT_LT(b.max_speed, 5e-3) << "not settled";
    phi1.push_back(a.pf.phi);
    phi2.push_back(b.pf.phi);
    bulk1.push_back(a.pf.phi_bulk);
    bulk2.push_back(b.pf.phi_bulk);
    f1.push_back(a.f);
    f2.push_back(b.f);
  }
  // Tolerance: 2 combined sem plus a floor (1e-3 for phi; 3/N = 0.01 for f, three rods of 300).
  for (const auto& [name, a, b, floor] : {std::tuple{"phi", stats(phi1), stats(phi2), 1e-3},
                                          std::tuple{"phi_bulk", stats(bulk1), stats(bulk2), 1e-3},
                                          std::tuple{"f", stats(f1), stats(f2), 3.0 / kN}}) {
    const double err = combined_sem(a, b);
    std::cout << "[dt] " << name << ": dt " << a.mean << " +- " << a.sem << ", dt/2 " << b.mean << " +- "
              << b.sem << ", change " << b.mean - a.mean << " (combined sem " << err << ")\n";
    EXPECT_LT(std::fabs(a.mean - b.mean), 2.0 * err + floor) << name;
  }
  EXPECT_GT(stats(f1).mean, 0.05) << "the column must yield for f to test anything";
}
