#pragma once
// Time-step convergence where it is deterministic: a few rods meeting each other or the floor,
// run at a time step dt and at a 16x smaller reference step, and the rods' velocities and
// angular velocities compared after the encounter. Shared by the short forms of the time-step
// validations (val_timestep_short.cpp, l = 5; val_timestep_l40_short.cpp, l = 40;
// val_timestep_scan_short.cpp, the scan's corners l = 0.1 and 20 at mu = 1). The contacts
// that limit the time step are those near the tips: the lever arm l/2 gives each rod there the
// effective mass m/(1 + (l/2)^2 m/I) ~ m/4 for any l >> d (I ~ m l^2/12), the pair m_eff ~ 1/8 and
// a contact time t_c = pi sqrt(m_eff/k_n) ~ 1.1 tau.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <iostream>
#include <string>
#include <vector>

#include "core/quat.hpp"
#include "engine/simulation.hpp"

namespace rodpile::validation {

struct Encounter {
  std::string name;
  Vec3 xb;             ///< centre of rod B (rod A lies along x at the origin)
  Vec3 ub;             ///< axis of rod B
  Vec3 vb;             ///< velocity of rod B (A is at rest)
  Vec3 wb;             ///< angular velocity of rod B
  bool floor = false;  ///< B falls onto the paper's floor 0.05 d below its lowest point, under g
};

struct After {
  Vec3 v[2], w[2];
};

/// Rods of length l (A along x at the origin, or out of the way above for a floor encounter),
/// the default contact law at friction mu (the paper's 0.1 unless told; docs/model.md: k_n = 1,
/// k_t = 2/7, c_n = c_t = 0.5, gamma = 0.01, clipped) and the default floor (mu_W = 10, c = 2),
/// g = 1e-3 for floor encounters; the velocities after t_end.
inline After run_encounter(const Encounter& e, double length, double dt, double t_end, double mu = 0.1) {
  State st;
  st.shape = RodShape::uniform(1.0, length, 1.0);
  st.box.lo = {-200, -200, -200};
  st.box.hi = {200, 200, 200};
  st.box.periodic = {false, false, false};
  st.add_rod(0, e.floor ? Vec3{0, 0, 100} : Vec3{0, 0, 0}, quat_from_axis(Vec3{1, 0, 0}));
  st.add_rod(1, e.xb, quat_from_axis(e.ub));
  st.vel[1] = e.vb;
  st.angmom[1] = st.angmom_from_omega(1, e.wb);
  ForceField ff;
  ff.pair.mu = mu;
  if (e.floor) {
    ff.floor_enabled = true;
    ff.floor_z = e.xb.z - 0.5 * length * std::fabs(e.ub.z) / norm(e.ub) - 0.5 - 0.05;
    ff.gravity = {0, 0, -1e-3};
  }
  EngineOptions opt;
  opt.dt = dt;
  opt.threads = 1;
  Simulation sim(st, ff, opt);
  sim.run(static_cast<std::int64_t>(std::lround(t_end / dt)));
  After a;
  for (int i = 0; i < 2; ++i) {
    a.v[i] = sim.state().vel[i];
    a.w[i] = sim.state().omega(i);
  }
  if (!e.floor) {
    int pairs = 0;
    for (const ContactRecord& r : sim.contacts()) pairs += r.id_j >= 0 ? 1 : 0;
    EXPECT_EQ(pairs, 0) << e.name << ": still in contact at t = " << t_end;
  }
  return a;
}

/// Largest difference of two outcomes in units of B's approach speed U = |v_B|; angular
/// velocities enter as max(l/2, d/2) |dw|, the speed they give the tips (the surface, for l < d).
inline double outcome_difference(const After& a, const After& b, double U, double length) {
  const double arm = std::max(0.5 * length, 0.5);
  double worst = 0;
  for (int i = 0; i < 2; ++i) {
    worst = std::max(worst, norm(a.v[i] - b.v[i]) / U);
    worst = std::max(worst, arm * norm(a.w[i] - b.w[i]) / U);
  }
  return worst;
}

/// The encounters for rods of length l: B 0.05 d above A (or the floor), approaching at 0.2 d/tau
/// (the order of the columns' fall and flow speeds) and sliding at 0.1 d/tau, so that the
/// tangential spring and the Coulomb cap act.
inline std::vector<Encounter> tip_encounters(double length) {
  const double h = 0.5 * length;
  const double a = 0.35;  // 20 degrees
  return {
      // B across A, the two side contacts half a diameter from the tips: the stiffest contact.
      {"tip on tip, crossed", {h - 0.5, h - 0.5, 1.05}, {0, 1, 0}, {0.1, 0, -0.2}, {}},
      // B across A, B's tip on A's middle: m_eff = 1/(1 + 4) = 0.2.
      {"tip on middle, crossed", {0, h, 1.05}, {0, 1, 0}, {0.1, 0, -0.2}, {}},
      // B at 20 degrees to A, its tip at (h - 1, -0.3) so that the backbones cross above
      // x = h - 0.18, near both tips; B spinning about z.
      {"tip on tip, oblique",
       {h - 1.0 + h * std::cos(a), -0.3 + h * std::sin(a), 1.05},
       {std::cos(a), std::sin(a), 0},
       {0.1, 0, -0.2},
       {0, 0, 0.002}},
      // B tilted 30 degrees, its lower tip landing on the floor, sliding and spinning.
      {"tip on the floor",
       {0, 0, 10},
       {std::cos(0.5236), 0, std::sin(0.5236)},
       {0.1, 0, -0.2},
       {0, 0.002, 0},
       true},
  };
}

/// Every encounter at each of `dts` against the reference dt_ref; each outcome within `tol` of the
/// approach speed.
inline void check_encounters(double length, const std::vector<double>& dts, double dt_ref, double t_end,
                             double tol, double mu = 0.1) {
  for (const Encounter& e : tip_encounters(length)) {
    const double U = norm(e.vb);
    const After ref = run_encounter(e, length, dt_ref, t_end, mu);
    for (double dt : dts) {
      const double d = outcome_difference(run_encounter(e, length, dt, t_end, mu), ref, U, length);
      std::cout << "[dt l" << length << " mu " << mu << "] " << e.name << ": dt " << dt
                << " max |outcome - reference| / U = " << d << "\n";
      EXPECT_LT(d, tol) << e.name << " at dt " << dt;
    }
  }
}

}  // namespace rodpile::validation
