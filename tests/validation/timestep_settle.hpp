#pragma once
// Time-step convergence of a settle and a collapse (docs/timestep.md), shared by the CI tier's
// short form (val_timestep_short.cpp) and the long form (val_timestep_slow.cpp). Rods of length l fall
// under gravity onto the paper's floor (mu = 0.1 between rods, all other parameters the defaults
// of docs/model.md) at a time step dt and at a reference step dt_ref, for several seeds from the
// same minimised starts; then the y walls go. The settled packing fraction
// (analysis::packing_fraction) and f = N_out/N (analysis::count_outside) must change by less than
// their statistical error.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <tuple>
#include <vector>

#include "analysis/outside.hpp"
#include "analysis/packing.hpp"
#include "engine/simulation.hpp"
#include "protocol/generate.hpp"
#include "settle_stats.hpp"

namespace rodpile::validation {

struct TimeStepCase {
  int n = 300;                ///< rods
  double length = 5.0;        ///< l [d]
  double lxy = 13.0;          ///< Lx = Ly >= 2 (l + d + skin) = 12.8 for l = 5
  double phi0 = 0.2;          ///< random start
  double t_settle = 800.0;    ///< settling time [tau]; the free fall from the top takes ~250 tau at N = 300
  double t_collapse = 400.0;  ///< collapse time after the y walls go [tau]
  double dt = 0.01;           ///< the step under test [tau]
  double dt_ref = 0.005;      ///< the reference step [tau]
  std::vector<std::uint64_t> seeds{101, 102, 103};
  double max_speed = 5e-3;  ///< "settled": every rod slower than this at the end of the settle [d/tau]
  double f_min = 0.05;      ///< the column must yield at least this much for f to test anything
};

struct Settled {
  analysis::PackingFraction pf;
  double max_speed = 0;
  double f = 0;  ///< N_out / N after t_collapse without the y walls
};

inline State timestep_start(const TimeStepCase& c, std::uint64_t seed, double& floor_z) {
  const RodShape s = RodShape::uniform(1.0, c.length, 1.0);
  const double lz = c.n * s.volume() / (c.lxy * c.lxy * c.phi0);
  EngineOptions opt;
  opt.threads = 1;
  Simulation sim(random_rods(c.n, c.lxy, c.lxy, lz, s, seed), ForceField{}, opt);
  EXPECT_TRUE(sim.minimize(MinimizeParams{}).converged);
  State st = sim.state();
  st.box.periodic[2] = false;
  for (auto& im : st.image) im[2] = 0;
  floor_z = lowest_surface_z(st);
  return st;
}

inline Settled settle_and_collapse(const TimeStepCase& c, const State& st, double floor_z, double dt) {
  ForceField ff;
  ff.pair.mu = 0.1;
  ff.floor_enabled = true;
  ff.floor_z = floor_z;
  ff.gravity = {0, 0, -1e-3};
  EngineOptions opt;
  opt.dt = dt;
  opt.threads = 1;
  Simulation sim(st, ff, opt);
  sim.run(static_cast<std::int64_t>(std::lround(c.t_settle / dt)));
  Settled out{analysis::packing_fraction(sim.state(), floor_z), sim.thermo().max_speed};
  // The collapse as in the protocol: y opened, rods counted outside the settled box's y range.
  const double y_lo = sim.state().box.lo.y, y_hi = sim.state().box.hi.y;
  sim.open_axis(1);
  sim.run(static_cast<std::int64_t>(std::lround(c.t_collapse / dt)));
  out.f = analysis::count_outside(sim.state(), y_lo, y_hi).f;
  return out;
}

/// Every seed at dt and at dt_ref. Tolerance: the means of phi, phi_bulk and f agree within 2
/// combined sem plus a floor (1e-3 for phi; 3/N for f, three rods); every run has settled; the
/// mean f at dt exceeds f_min.
inline void compare_time_steps(const TimeStepCase& c) {
  std::vector<double> phi1, phi2, bulk1, bulk2, f1, f2;
  for (std::uint64_t seed : c.seeds) {
    double floor_z = 0;
    const State st = timestep_start(c, seed, floor_z);
    const auto t0 = std::chrono::steady_clock::now();
    const Settled a = settle_and_collapse(c, st, floor_z, c.dt);
    const Settled b = settle_and_collapse(c, st, floor_z, c.dt_ref);
    const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::cout << "[dt] N " << c.n << " seed " << seed << ": dt " << c.dt << " phi " << a.pf.phi << " bulk "
              << a.pf.phi_bulk << " | dt " << c.dt_ref << " phi " << b.pf.phi << " bulk " << b.pf.phi_bulk
              << " | max speed " << a.max_speed << ", " << b.max_speed << " | f " << a.f << ", " << b.f
              << " | " << sec << " s\n";
    EXPECT_LT(a.max_speed, c.max_speed) << "not settled";
    EXPECT_LT(b.max_speed, c.max_speed) << "not settled";
    phi1.push_back(a.pf.phi);
    phi2.push_back(b.pf.phi);
    bulk1.push_back(a.pf.phi_bulk);
    bulk2.push_back(b.pf.phi_bulk);
    f1.push_back(a.f);
    f2.push_back(b.f);
  }
  for (const auto& [name, a, b, floor] : {std::tuple{"phi", stats(phi1), stats(phi2), 1e-3},
                                          std::tuple{"phi_bulk", stats(bulk1), stats(bulk2), 1e-3},
                                          std::tuple{"f", stats(f1), stats(f2), 3.0 / c.n}}) {
    const double err = combined_sem(a, b);
    std::cout << "[dt] " << name << ": dt " << c.dt << " " << a.mean << " +- " << a.sem << ", dt " << c.dt_ref
              << " " << b.mean << " +- " << b.sem << ", change " << b.mean - a.mean << " (combined sem "
              << err << ")\n";
    EXPECT_LT(std::fabs(a.mean - b.mean), 2.0 * err + floor) << name;
  }
  EXPECT_GT(stats(f1).mean, c.f_min) << "the column must yield for f to test anything";
}

}  // namespace rodpile::validation
