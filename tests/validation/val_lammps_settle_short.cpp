// Validation part 1b: a few hundred spheres settling under gravity onto a frictional floor,
// rodpile against LAMMPS (pair gran/hooke/history + fix wall/gran hooke/history zplane). Until
// 2026-12-21 this was val_lammps_settle_slow; it now takes about 30 s and runs whole in the CI
// tier's Release pass (not under the sanitizers). Both codes start from the same minimised random
// configuration; the trajectories diverge (the packing is chaotic), so only the settled packing
// fraction is compared, within its seed-to-seed statistics.
//
// Mapping (docs/validation.md): pair as in val_lammps.cpp (gamma_n = c_n / m_eff with m_eff = 1/2);
// the floor acts on the sphere centre as one site in both codes, with m_eff = m = 1, so the wall's
// gamma_n = c_n and gamma_t = c_t; rolling resistance gamma = 0 on both pair and floor (LAMMPS
// has none); clip_normal = true <-> limit_damping between spheres; the floor is unclipped in both
// (fix wall/gran of this LAMMPS version has no limit_damping).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <iostream>

#include "analysis/packing.hpp"
#include "engine/simulation.hpp"
#include "lammps_driver.hpp"
#include "protocol/generate.hpp"
#include "settle_stats.hpp"

using namespace rodpile;
using namespace rodpile::validation;

namespace {

constexpr int kN = 360;         // spheres
constexpr double kL = 6.6;      // Lx = Ly [d]
constexpr double kPhi0 = 0.25;  // of the random start
constexpr double kG = 1e-3;     // gravity [d/tau^2]
constexpr double kDt = 0.02;    // both codes
constexpr int kSteps = 50000;   // 1000 tau: free fall of the top layer takes ~150 tau

ContactParams pair_law() { return ContactParams{1.0, 2.0 / 7.0, 0.5, 0.5, 0.3, 0.0, true}; }
// fix wall/gran of LAMMPS 29Sep2021 has no limit_damping keyword: the floor runs unclipped in both codes.
ContactParams floor_law() { return ContactParams{1.0, 2.0 / 7.0, 2.0, 2.0, 10.0, 0.0, false}; }

struct Start {
  State st;
  double floor_z = 0, top = 0;
};

/// Random spheres at phi0 in a periodic box, overlaps removed by the frictionless minimiser, then
/// z opened and the floor put just below the lowest sphere (the paper's protocol, for l = 0).
Start prepare(std::uint64_t seed) {
  const RodShape s = RodShape::uniform(1.0, 0.0, 1.0);
  const double lz = kN * s.volume() / (kL * kL * kPhi0);
  EngineOptions opt;
  opt.threads = 1;  // a few hundred rods: threads only add fork/join cost (and stall on a loaded machine)
  Simulation sim(random_rods(kN, kL, kL, lz, s, seed), ForceField{}, opt);
  const MinimizeResult r = sim.minimize(MinimizeParams{});
  EXPECT_TRUE(r.converged);
  Start out;
  out.st = sim.state();
  out.st.box.periodic[2] = false;
  for (auto& im : out.st.image) im[2] = 0;
  out.floor_z = lowest_surface_z(out.st);
  out.top = out.floor_z + lz + 10.0;
  out.st.box.lo.z = out.floor_z;
  out.st.box.hi.z = out.top;
  return out;
}

analysis::PackingFraction settle_rodpile(const Start& s0) {
  ForceField ff;
  ff.pair = pair_law();
  ff.floor_enabled = true;
  ff.floor_z = s0.floor_z;
  ff.floor = floor_law();
  ff.gravity = {0, 0, -kG};
  EngineOptions opt;
  opt.dt = kDt;
  opt.threads = 1;
  Simulation sim(s0.st, ff, opt);
  sim.run(kSteps);
  std::cout << "[settle] rodpile max speed at the end " << sim.thermo().max_speed << "\n";
  EXPECT_LT(sim.thermo().max_speed, 2e-3) << "rodpile: not settled";
  return analysis::packing_fraction(sim.state(), s0.floor_z);
}

bool settle_lammps(const std::string& exe, const Start& s0, std::uint64_t seed,
                   analysis::PackingFraction& out, std::string& why) {
  const fs::path dir = scratch_dir("lammps_settle_" + std::to_string(seed));
  std::vector<LmpAtom> atoms;
  for (std::size_t i = 0; i < s0.st.size(); ++i)
    atoms.push_back(LmpAtom{static_cast<long>(i + 1), s0.st.pos[i], {}, {}});
  write_sphere_data(dir / "data.txt", {0, 0, s0.floor_z}, {kL, kL, s0.top}, atoms);
  const ContactParams p = pair_law(), w = floor_law();
  const double meff_pair = 0.5, meff_wall = 1.0;
  const LmpRun r = run_lammps(exe, dir, lammps_script("settle.in"),
                              {{"data", "data.txt"},
                               {"out", "final.dump"},
                               {"floorz", fmt(s0.floor_z)},
                               {"kn", fmt(p.kn)},
                               {"kt", fmt(p.kt)},
                               {"gn", fmt(p.cn / meff_pair)},
                               {"gt", fmt(p.ct / meff_pair)},
                               {"xmu", fmt(p.mu)},
                               {"damp", "1"},
                               {"wkn", fmt(w.kn)},
                               {"wkt", fmt(w.kt)},
                               {"wgn", fmt(w.cn / meff_wall)},
                               {"wgt", fmt(w.ct / meff_wall)},
                               {"wxmu", fmt(w.mu)},
                               {"wdamp", "1"},
                               {"g", fmt(kG)},
                               {"dt", fmt(kDt)},
                               {"nsteps", std::to_string(kSteps)}},
                              600);
  const auto final_atoms = read_dump(dir / "final.dump");
  if (r.rc != 0 || final_atoms.size() != s0.st.size()) {
    why = "LAMMPS failed (rc " + std::to_string(r.rc) + "):\n" + r.screen;
    return false;
  }
  State st = s0.st;
  double vmax = 0;
  for (std::size_t i = 0; i < st.size(); ++i) {
    st.pos[i] = final_atoms[i].x;
    vmax = std::max(vmax, norm(final_atoms[i].v));
  }
  std::cout << "[settle] lammps max speed at the end " << vmax << "\n";
  EXPECT_LT(vmax, 2e-3) << "LAMMPS: not settled";
  out = analysis::packing_fraction(st, s0.floor_z);
  return true;
}

}  // namespace

// Four seeds per code. The settled phi (paper convention, topmost centre) and the bulk phi
// (central slab) of the two codes agree within 3 combined standard errors of the mean.
TEST(LammpsSettle, SpherePackingFractionMatches) {
  const std::string exe = lammps_binary();
  if (exe.empty())
    GTEST_SKIP() << "LAMMPS binary not found (lmp, lmp_serial or lmp_stable; or set RODPILE_LAMMPS). "
                    "scripts/setup.sh installs the Debian package 'lammps'.";
  std::vector<double> ours_phi, ours_bulk, lmp_phi, lmp_bulk;
  for (std::uint64_t seed : {11u, 12u, 13u, 14u}) {
    using clock = std::chrono::steady_clock;
    const auto t0 = clock::now();
    const Start s0 = prepare(seed);
    const auto t1 = clock::now();
    const analysis::PackingFraction a = settle_rodpile(s0);
    const auto t2 = clock::now();
    analysis::PackingFraction b;
    std::string why;
    ASSERT_TRUE(settle_lammps(exe, s0, seed, b, why)) << why;
    const auto t3 = clock::now();
    auto sec = [](auto d) { return std::chrono::duration<double>(d).count(); };
    std::cout << "[settle] seed " << seed << " wall time: prepare " << sec(t1 - t0) << " s, rodpile "
              << sec(t2 - t1) << " s, lammps " << sec(t3 - t2) << " s\n";
    std::cout << "[settle] seed " << seed << ": rodpile phi " << a.phi << " bulk " << a.phi_bulk
              << " | lammps phi " << b.phi << " bulk " << b.phi_bulk << "\n";
    ours_phi.push_back(a.phi);
    ours_bulk.push_back(a.phi_bulk);
    lmp_phi.push_back(b.phi);
    lmp_bulk.push_back(b.phi_bulk);
  }
  for (const auto& [name, a, b] : {std::tuple{"phi", stats(ours_phi), stats(lmp_phi)},
                                   std::tuple{"phi_bulk", stats(ours_bulk), stats(lmp_bulk)}}) {
    const double err = combined_sem(a, b);
    std::cout << "[settle] " << name << ": rodpile " << a.mean << " +- " << a.sem << ", lammps " << b.mean
              << " +- " << b.sem << ", difference " << a.mean - b.mean << " (combined sem " << err << ")\n";
    EXPECT_LT(std::fabs(a.mean - b.mean), 3.0 * err + 2e-3) << name;
  }
}
