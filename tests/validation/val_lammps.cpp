// Validation part 1a: two-sphere collisions against LAMMPS pair gran/hooke/history
// (docs/validation.md). rodpile runs rods of length l = 0 (spheres of diameter 1, mass 1); LAMMPS
// runs atom_style sphere with the same initial state; the velocities and angular velocities after
// the collision must agree to 1e-3 of the collision's velocity scale.
//
// Parameter mapping, rodpile ContactParams -> LAMMPS gran/hooke/history Kn Kt gamma_n gamma_t xmu dampflag:
//   Kn = kn, Kt = kt, xmu = mu,
//   gamma_n = cn / m_eff, gamma_t = ct / m_eff   (LAMMPS damps with m_eff*gamma; m_eff = 1/2 here),
//   dampflag = (ct > 0),
//   clip_normal = true  <->  keyword limit_damping,
//   gamma (rolling/twisting) = 0: gran/hooke/history has no rolling resistance.
// Where the two laws differ (docs/validation.md): (a) the Coulomb rule while sliding with tangential
// damping (LAMMPS resets the spring so that spring + damping equals the cap; rodpile shortens the
// spring to the cap, then caps the sum), which matters only for stick-slip with ct > 0; (b) the
// lever arm of the contact force, R in LAMMPS and R - delta/2 in rodpile, an O(delta/d) effect kept
// below 1e-4 here by a small impact speed (all forces are linear in the speed); (c) the order of
// projecting and incrementing the tangential spring, O(dt * rotation per step).
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>
#include <string>

#include "engine/simulation.hpp"
#include "lammps_driver.hpp"

using namespace rodpile;
using namespace rodpile::validation;

namespace {

constexpr double kR = 0.5;    // sphere radius
constexpr double kV0 = 1e-4;  // velocity scale of the collisions [d/tau]
constexpr double kDt = 1e-3;  // time step, both codes
constexpr int kSteps = 4000;  // 4 tau: approach plus a contact time of ~2.3 tau

struct Collision {
  std::string name;
  double V;  // velocity scale
  ContactParams p;
  Vec3 x1, x2, v1, v2, w1, w2;
};

struct Outcome {
  Vec3 x[2], v[2], w[2];
};

/// Two spheres whose surfaces are 2e-6 apart along n (from 1 to 2), centred on the origin.
Collision make(const std::string& name, const ContactParams& p, Vec3 n, const Vec3& v1, const Vec3& v2,
               const Vec3& w1 = {}, const Vec3& w2 = {}, double V = kV0) {
  n = n / norm(n);
  const double half = 0.5 * (1.0 + 2e-6);
  return Collision{name, V, p, -half * n, half * n, V * v1, V * v2, V * w1, V * w2};
}

Outcome run_rodpile(const Collision& c) {
  State st;
  st.shape = RodShape::uniform(1.0, 0.0, 1.0);
  st.box.lo = {-5, -5, -5};
  st.box.hi = {5, 5, 5};
  st.box.periodic = {false, false, false};
  st.add_rod(1, c.x1, Quat{});
  st.add_rod(2, c.x2, Quat{});
  st.vel[0] = c.v1;
  st.vel[1] = c.v2;
  st.angmom[0] = st.angmom_from_omega(0, c.w1);
  st.angmom[1] = st.angmom_from_omega(1, c.w2);
  ForceField ff;
  ff.pair = c.p;
  EngineOptions opt;
  opt.dt = kDt;
  opt.threads = 1;
  Simulation sim(st, ff, opt);
  sim.run(kSteps);
  Outcome o;
  for (int i = 0; i < 2; ++i) {
    o.x[i] = sim.state().pos[i];
    o.v[i] = sim.state().vel[i];
    o.w[i] = sim.state().omega(i);
  }
  return o;
}

bool run_lammps_collision(const std::string& exe, const Collision& c, Outcome& o, std::string& why) {
  const fs::path dir = scratch_dir("lammps_" + c.name);
  write_sphere_data(dir / "data.txt", {-5, -5, -5}, {5, 5, 5},
                    {LmpAtom{1, c.x1, c.v1, c.w1}, LmpAtom{2, c.x2, c.v2, c.w2}});
  const double meff = 0.5;  // two unit masses
  const int damp = c.p.ct > 0.0 ? 1 : 0;
  const LmpRun r = run_lammps(exe, dir, lammps_script("collision.in"),
                              {{"data", "data.txt"},
                               {"out", "final.dump"},
                               {"kn", fmt(c.p.kn)},
                               {"kt", fmt(c.p.kt)},
                               {"gn", fmt(c.p.cn / meff)},
                               {"gt", fmt(c.p.ct / meff)},
                               {"xmu", fmt(c.p.mu)},
                               {"damp", std::to_string(damp)},
                               {"clip", c.p.clip_normal ? "1" : "0"},
                               {"dt", fmt(kDt)},
                               {"nsteps", std::to_string(kSteps)}},
                              60);
  const auto atoms = read_dump(dir / "final.dump");
  if (r.rc != 0 || atoms.size() != 2) {
    why = "LAMMPS failed (rc " + std::to_string(r.rc) + "):\n" + r.screen;
    return false;
  }
  for (int i = 0; i < 2; ++i) {
    o.x[i] = atoms[i].x;
    o.v[i] = atoms[i].v;
    o.w[i] = atoms[i].w;
  }
  return true;
}

/// Compare the two outcomes; returns the largest difference in units of the collision's
/// velocity scale U = |v1 - v2| + R (|w1| + |w2|) (angular velocities enter as R w).
double compare(const Collision& c, const Outcome& a, const Outcome& b) {
  const double U = norm(c.v1 - c.v2) + kR * (norm(c.w1) + norm(c.w2));
  double worst = 0;
  for (int i = 0; i < 2; ++i) {
    worst = std::max(worst, norm(a.v[i] - b.v[i]) / U);
    worst = std::max(worst, kR * norm(a.w[i] - b.w[i]) / U);
  }
  return worst;
}

void report(const Collision& c, const Outcome& ours, const Outcome& lmp, double diff) {
  std::cout.precision(6);
  const double kV = c.V;
  std::cout << "[lammps] " << c.name << ": max |diff|/U = " << diff << "\n";
  for (int i = 0; i < 2; ++i) {
    std::cout << "   sphere " << i + 1 << " v/V rodpile (" << ours.v[i].x / kV << ", " << ours.v[i].y / kV
              << ", " << ours.v[i].z / kV << ") lammps (" << lmp.v[i].x / kV << ", " << lmp.v[i].y / kV
              << ", " << lmp.v[i].z / kV << ")\n";
    std::cout << "            Rw/V rodpile (" << kR * ours.w[i].x / kV << ", " << kR * ours.w[i].y / kV
              << ", " << kR * ours.w[i].z / kV << ") lammps (" << kR * lmp.w[i].x / kV << ", "
              << kR * lmp.w[i].y / kV << ", " << kR * lmp.w[i].z / kV << ")\n";
  }
}

ContactParams law(double cn, double ct, double mu, bool clip) {
  return ContactParams{1.0, 2.0 / 7.0, cn, ct, mu, 0.0, clip};
}

#define SKIP_WITHOUT_LAMMPS()                                                                        \
  if (lammps_binary().empty())                                                                       \
  GTEST_SKIP() << "LAMMPS binary not found (lmp, lmp_serial or lmp_stable; or set RODPILE_LAMMPS). " \
                  "scripts/setup.sh installs the Debian package 'lammps'."

/// Run both codes, check that the collision is over, return the largest difference / U.
double collide(const Collision& c) {
  const std::string exe = lammps_binary();
  Outcome lmp;
  std::string why;
  EXPECT_TRUE(run_lammps_collision(exe, c, lmp, why)) << why;
  if (!why.empty()) return 1e9;
  const Outcome ours = run_rodpile(c);
  // The collision must be over in both codes: surfaces apart and receding.
  for (const Outcome* o : {&ours, static_cast<const Outcome*>(&lmp)}) {
    EXPECT_GT(norm(o->x[1] - o->x[0]), 1.0) << c.name << ": still in contact after " << kSteps << " steps";
    EXPECT_GT(dot(o->v[1] - o->v[0], o->x[1] - o->x[0]), 0.0) << c.name << ": not receding";
  }
  const double diff = compare(c, ours, lmp);
  report(c, ours, lmp, diff);
  return diff;
}

void check(const Collision& c, double tol) { EXPECT_LT(collide(c), tol) << c.name; }

const Vec3 ex{1, 0, 0};

}  // namespace

// Normal damping c_n = 0.5 (gamma_n = 1), no-attraction clip (limit_damping): e = 0.4008.
TEST(LammpsSpheres, HeadOnDampedClipped) {
  SKIP_WITHOUT_LAMMPS();
  check(make("head_on_clipped", law(0.5, 0.5, 0.5, true), ex, {1, 0, 0}, {-1, 0, 0}), 1e-3);
}

// Same without the clip (attractive damping at the end of the contact): e = 0.3050.
TEST(LammpsSpheres, HeadOnDampedUnclipped) {
  SKIP_WITHOUT_LAMMPS();
  check(make("head_on_unclipped", law(0.5, 0.5, 0.5, false), ex, {1, 0, 0}, {-1, 0, 0}), 1e-3);
}

// Oblique impact with a small tangential velocity and mu = 1: the spring sticks for most of the
// contact and slips only as f_n -> 0 at the end. c_t = 0 (dampflag 0), where the two Coulomb rules
// coincide exactly.
TEST(LammpsSpheres, ObliqueSticking) {
  SKIP_WITHOUT_LAMMPS();
  check(make("oblique_sticking", law(0.5, 0.0, 1.0, true), ex, {1, 0.3, 0}, {-1, 0, 0.1}), 1e-3);
}

// Gross sliding with tangential damping: psi = v_t/(mu v_n) = 20 >> 3.5 (1 + e), so the contact
// slides from the first step to the last and both codes apply |f_t| = mu |f_n| against v_t.
TEST(LammpsSpheres, ObliqueGrossSlidingDamped) {
  SKIP_WITHOUT_LAMMPS();
  check(make("oblique_sliding", law(0.5, 0.5, 0.1, true), ex, {1, 2, 0}, {-1, -2, 0}), 1e-3);
}

// Head-on impact of a spinning sphere (R w = 2 V about z), mu = 1, c_t = 0: friction converts spin
// into translation while the contact mostly sticks.
TEST(LammpsSpheres, SpinSticking) {
  SKIP_WITHOUT_LAMMPS();
  check(make("spin_sticking", law(0.5, 0.0, 1.0, true), ex, {1, 0, 0}, {-1, 0, 0}, {0, 0, 4}), 1e-3);
}

// Fast spin (R w = 10 V) with mu = 0.1 and tangential damping: gross sliding throughout.
TEST(LammpsSpheres, SpinGrossSlidingDamped) {
  SKIP_WITHOUT_LAMMPS();
  check(make("spin_sliding", law(0.5, 0.5, 0.1, true), ex, {1, 0, 0}, {-1, 0, 0}, {0, 20, 0}), 1e-3);
}

// Fully 3D: tilted normal, both spheres spinning about skew axes, mu = 0.3, c_t = 0: stick, slip
// and re-stick within one contact; the Coulomb rules coincide for c_t = 0.
TEST(LammpsSpheres, Oblique3DStickSlip) {
  SKIP_WITHOUT_LAMMPS();
  check(make("oblique_3d", law(0.5, 0.0, 0.3, true), Vec3{1, 0.4, -0.3}, {0.8, 0.3, -0.2}, {-0.6, 0.1, 0.4},
             {1, -2, 0.5}, {-0.5, 0.7, 1.5}),
        1e-3);
}

// Where the laws legitimately differ: stick-slip WITH tangential damping. The spring left after a
// slip differs by c_t |v_t| / k_t, so the outcomes differ by more than round-off; documented in
// docs/validation.md, checked here only to stay within 3e-2 of U.
TEST(LammpsSpheres, Oblique3DStickSlipTangentialDampingDiffers) {
  SKIP_WITHOUT_LAMMPS();
  check(make("oblique_3d_damped", law(0.5, 0.5, 0.3, true), Vec3{1, 0.4, -0.3}, {0.8, 0.3, -0.2},
             {-0.6, 0.1, 0.4}, {1, -2, 0.5}, {-0.5, 0.7, 1.5}),
        3e-2);
}

// The same stick-slip with tangential damping under contact.coulomb_rule = "lammps" (spring plus
// damping left at the cap, as gran/hooke/history does): the 1.6e-2 of the test above must fall to
// the level of the remaining lever-arm and update-order differences, below 1e-4 of U.
TEST(LammpsSpheres, Oblique3DStickSlipTangentialDampingLammpsRule) {
  SKIP_WITHOUT_LAMMPS();
  ContactParams p = law(0.5, 0.5, 0.3, true);
  p.coulomb = CoulombRule::lammps;
  check(make("oblique_3d_damped_lammps_rule", p, Vec3{1, 0.4, -0.3}, {0.8, 0.3, -0.2}, {-0.6, 0.1, 0.4},
             {1, -2, 0.5}, {-0.5, 0.7, 1.5}),
        1e-4);
}

// Gross sliding and spin sliding with tangential damping under the lammps rule: the same as LAMMPS
// to 1e-4 as well (under the spring rule they agree to 1e-3 above).
TEST(LammpsSpheres, GrossSlidingDampedLammpsRule) {
  SKIP_WITHOUT_LAMMPS();
  ContactParams p = law(0.5, 0.5, 0.1, true);
  p.coulomb = CoulombRule::lammps;
  check(make("oblique_sliding_lammps_rule", p, ex, {1, 2, 0}, {-1, -2, 0}), 1e-4);
  check(make("spin_sliding_lammps_rule", p, ex, {1, 0, 0}, {-1, 0, 0}, {0, 20, 0}), 1e-4);
}

// The one geometric difference: LAMMPS applies the tangential force at the lever arm R, rodpile at
// the middle of the overlap, R - delta/2. Repeat SpinSticking at impact speeds 100 and 1000 times
// larger (delta_max = V sqrt(2) ~ 1.4e-2 and 1.4e-1): the difference grows in proportion to
// delta_max, which shows it is this O(delta/d) effect and nothing else.
TEST(LammpsSpheres, LeverArmDifferenceIsOrderOverlap) {
  SKIP_WITHOUT_LAMMPS();
  const Collision a =
      make("spin_sticking_v1e-2", law(0.5, 0.0, 1.0, true), ex, {1, 0, 0}, {-1, 0, 0}, {0, 0, 4}, {}, 1e-2);
  const Collision b =
      make("spin_sticking_v1e-1", law(0.5, 0.0, 1.0, true), ex, {1, 0, 0}, {-1, 0, 0}, {0, 0, 4}, {}, 1e-1);
  const double da = collide(a), db = collide(b);
  const double delta_max = 1e-2 * std::sqrt(2.0);  // 2V sqrt(m_eff/k_n) for V = 1e-2
  EXPECT_LT(da, 0.5 * delta_max);
  EXPECT_NEAR(db / da, 10.0, 3.0) << da << " " << db;
}
