// The contact law of eqs. (1)-(3) as pure functions, against hand-derived values.
#include <gtest/gtest.h>

#include <cmath>

#include "physics/contact_law.hpp"
#include "physics/rigid_body.hpp"

using namespace rodpile;

// f_n = +k_n delta n - c_n v_n: repulsive along n (from j to i), the corrected sign of eq. (1).
TEST(ContactLaw, NormalForceIsRepulsiveAndDamped) {
  ContactParams p;
  p.kn = 2.0;
  p.cn = 0.5;
  Vec3 xi;
  const Vec3 n{0, 0, 1};
  // i approaching j (v_n = -0.1): f_n = 2*0.01 + 0.5*0.1 = 0.07
  const ContactForce f = contact_force(p, n, 0.01, Vec3{0, 0, -0.1}, xi, 0.0);
  EXPECT_NEAR(f.fn.z, 0.07, 1e-15);
  EXPECT_EQ(f.fn.x, 0.0);
  // separating fast: k delta - c v_n < 0 is clipped to 0 (no attraction) unless clipping is off
  const ContactForce g = contact_force(p, n, 0.01, Vec3{0, 0, 1.0}, xi, 0.0);
  EXPECT_EQ(g.fn.z, 0.0);
  p.clip_normal = false;
  const ContactForce h = contact_force(p, n, 0.01, Vec3{0, 0, 1.0}, xi, 0.0);
  EXPECT_NEAR(h.fn.z, 0.02 - 0.5, 1e-15);
}

// Tangential spring: xi += v_t dt, f_t = -k_t xi - c_t v_t; Coulomb cap |f_t| <= mu |f_n| and
// then k_t |xi| = mu |f_n| exactly.
TEST(ContactLaw, TangentialSpringAndCoulombCap) {
  ContactParams p;
  p.kt = 0.5;
  p.ct = 0.0;
  p.mu = 0.2;
  const Vec3 n{0, 0, 1};
  Vec3 xi;
  ContactForce f = contact_force(p, n, 0.1, Vec3{0.01, 0, 0}, xi, 1.0);  // f_n = 0.1, cap 0.02
  EXPECT_NEAR(xi.x, 0.01, 1e-15);
  EXPECT_NEAR(f.ft.x, -0.005, 1e-15);
  EXPECT_FALSE(f.sliding);
  for (int k = 0; k < 10; ++k) f = contact_force(p, n, 0.1, Vec3{0.01, 0, 0}, xi, 1.0);
  EXPECT_TRUE(f.sliding);
  EXPECT_NEAR(norm(f.ft), 0.02, 1e-15);
  EXPECT_NEAR(p.kt * norm(xi), 0.02, 1e-15);
}

// A turning normal keeps |xi| (no elastic energy created) and xi stays in the tangent plane.
TEST(ContactLaw, HistoryProjectionKeepsLengthInTangentPlane) {
  const Vec3 xi{0.3, -0.2, 0.0};
  const Vec3 n = Vec3{0.1, 0.2, 1.0} / norm(Vec3{0.1, 0.2, 1.0});
  const Vec3 p = project_history(xi, n);
  EXPECT_NEAR(norm(p), norm(xi), 1e-15);
  EXPECT_NEAR(dot(p, n), 0.0, 1e-15);
}

// Loading below the Coulomb limit and unloading along the same path returns the stored energy:
// the work done by the spring force over the closed path is zero (to O(dt) of the Riemann sum,
// which cancels exactly for a symmetric load/unload with midpoint forces).
TEST(ContactLaw, ElasticLoadUnloadReturnsStoredEnergy) {
  ContactParams p;
  p.ct = 0.0;
  p.mu = 10.0;
  const Vec3 n{0, 0, 1};
  Vec3 xi;
  const double dt = 0.01, v = 0.05;
  double work_on_i = 0;  // work done by the contact on the relative motion
  for (int s = 0; s < 100; ++s) {
    const Vec3 before = -p.kt * xi;
    const ContactForce f = contact_force(p, n, 0.1, Vec3{v, 0, 0}, xi, dt);
    work_on_i += 0.5 * dot(before + f.ft, Vec3{v, 0, 0}) * dt;  // trapezoid, exact for linear springs
  }
  const double stored = 0.5 * p.kt * norm2(xi);
  EXPECT_NEAR(-work_on_i, stored, 1e-15);
  for (int s = 0; s < 100; ++s) {
    const Vec3 before = -p.kt * xi;
    const ContactForce f = contact_force(p, n, 0.1, Vec3{-v, 0, 0}, xi, dt);
    work_on_i += 0.5 * dot(before + f.ft, Vec3{-v, 0, 0}) * dt;
  }
  EXPECT_NEAR(work_on_i, 0.0, 1e-15);
  EXPECT_NEAR(norm(xi), 0.0, 1e-15);
}

// A sliding contact never injects energy: over any loading history the work done by the
// tangential force on the relative motion never exceeds what is stored in the spring,
// W_contact(t) + E_spring(t) <= E_spring(0) = 0 at every step (random tangential velocities).
TEST(ContactLaw, SlidingNeverInjectsEnergy) {
  ContactParams p;
  p.ct = 0.1;
  p.mu = 0.3;
  const Vec3 n{0, 0, 1};
  Vec3 xi;
  const double dt = 0.01;
  double work = 0;
  unsigned seed = 12345;
  auto rnd = [&]() {
    seed = seed * 1103515245u + 12345u;
    return ((seed >> 8) & 0xffff) / 32768.0 - 1.0;
  };
  for (int s = 0; s < 20000; ++s) {
    const Vec3 vt{rnd(), rnd(), 0};
    const ContactForce f = contact_force(p, n, 0.1 * (1.5 + std::sin(0.01 * s)), vt, xi, dt);
    work += dot(f.ft, vt) * dt;  // work of the contact force on the relative motion
    ASSERT_LE(work + 0.5 * p.kt * norm2(xi), 1e-12) << "step " << s;
  }
}

// Rolling/twisting torque, eq. (3) with gamma_t = gamma_r: tau_i = -gamma (w_i - w_j).
TEST(ContactLaw, RollingTorque) {
  const Vec3 t = rolling_torque(0.01, Vec3{1, 2, 3}, Vec3{0, 1, -1});
  EXPECT_NEAR(t.x, -0.01, 1e-16);
  EXPECT_NEAR(t.y, -0.01, 1e-16);
  EXPECT_NEAR(t.z, -0.04, 1e-16);
}

// Orientation stays unit length over 10^7 free-rotation steps (|q| - 1 below 1e-12), and the
// free precession is exact: after time t the axis has turned about L by |L| t / I_perp.
TEST(RigidBody, FreeRotationStaysUnitAndPrecessesExactly) {
  const double Ip = 9.557, Ia = 0.1234, dt = 0.01;
  const Vec3 L{0.3, -0.1, 0.5};
  Quat q = quat_from_axis(Vec3{1, 0, 0});
  const Vec3 u0 = axis_of(q);
  const std::int64_t nsteps = 10000000;
  for (std::int64_t s = 0; s < nsteps; ++s) q = free_rotation(q, L, 1.0 / Ip, 1.0 / Ia - 1.0 / Ip, dt);
  EXPECT_LT(std::fabs(norm(q) - 1.0), 1e-12);
  const double angle = norm(L) / Ip * dt * static_cast<double>(nsteps);
  const Vec3 expect = rotate(quat_from_rotation_vector(angle * L / norm(L)), u0);
  const Vec3 u = axis_of(q);
  EXPECT_NEAR(u.x, expect.x, 1e-6);
  EXPECT_NEAR(u.y, expect.y, 1e-6);
  EXPECT_NEAR(u.z, expect.z, 1e-6);
}

// ---------------------------------------------------------------------------------------------
// The slip accumulator (ContactForce::slip, summed by the engine per contact) and the two
// Coulomb rules (CoulombRule::spring, CoulombRule::lammps) against their formulas.

namespace {

ContactParams rule_params(CoulombRule r, double ct) {
  ContactParams p;
  p.kn = 1.0;
  p.kt = 2.0 / 7.0;
  p.cn = 0.0;  // constant overlap below: f_n = k_n delta exactly
  p.ct = ct;
  p.mu = 0.1;
  p.coulomb = r;
  return p;
}

}  // namespace

// A contact held below its cap never slips, even while f_n decreases slowly (its cap shrinks from
// mu k_n 0.010 to mu k_n 0.008 over 1000 steps) as long as k_t |xi| stays below it: slip = 0 exactly
// in every step, no flag, and the spring is untouched (here xi0 = 0.002 d: k_t |xi| = 5.7e-4 < 8e-4).
TEST(SlipAccumulator, HeldBelowTheCapNeverSlips) {
  for (const CoulombRule r : {CoulombRule::spring, CoulombRule::lammps}) {
    const ContactParams p = rule_params(r, 0.5);
    Vec3 xi{0.002, 0, 0};
    double slip = 0;
    const Vec3 n{0, 0, 1};
    for (int s = 0; s <= 1000; ++s) {
      const double delta = 0.010 - 0.002 * s / 1000.0;
      const ContactForce f = contact_force(p, n, delta, Vec3{}, xi, 0.01);
      EXPECT_FALSE(f.sliding) << "step " << s;
      EXPECT_FALSE(f.spring_cap);
      slip += f.slip;
    }
    EXPECT_EQ(slip, 0.0);
    EXPECT_EQ(xi.x, 0.002);
  }
}

// Pulled at constant tangential speed v past its cap at constant overlap: everything is along x,
// so the slip summed over the steps is the imposed displacement minus the spring's final stretch,
//   sum slip = v T - |xi(T)|,
// and |xi(T)| is the cap's: mu f_n / k_t (spring rule) or (mu f_n - c_t v) / k_t (lammps rule:
// spring plus damping at the cap). Tolerance 1e-12 d (rounding of 2000 additions of ~1e-5).
TEST(SlipAccumulator, PulledPastTheCapSlipsTheImposedDisplacementLessTheStretch) {
  const double v = 1e-3, dt = 0.01, delta = 0.01;
  const int steps = 2000;  // v T = 0.02 d, the cap's stretch 3.5e-3 d: slides for most of it
  for (const CoulombRule r : {CoulombRule::spring, CoulombRule::lammps}) {
    for (const double ct : {0.0, 0.5}) {
      SCOPED_TRACE(testing::Message() << "rule " << static_cast<int>(r) << ", c_t " << ct);
      const ContactParams p = rule_params(r, ct);
      Vec3 xi{};
      double slip = 0;
      bool slid = false;
      for (int s = 0; s < steps; ++s) {
        const ContactForce f = contact_force(p, Vec3{0, 0, 1}, delta, Vec3{v, 0, 0}, xi, dt);
        slip += f.slip;
        slid = slid || f.sliding;
        EXPECT_LE(norm(f.ft), p.mu * p.kn * delta * (1 + 1e-15));
      }
      const double cap = p.mu * p.kn * delta;
      const double stretch = r == CoulombRule::spring ? cap / p.kt : (cap - ct * v) / p.kt;
      EXPECT_TRUE(slid);
      EXPECT_NEAR(xi.x, stretch, 1e-15);
      EXPECT_NEAR(slip, v * steps * dt - stretch, 1e-12);
    }
  }
}

// A contact opening fast (v_n > k_n delta / c_n): f_n is clipped to 0, so the cap is 0. It is
// flagged as sliding and opening; the spring rule takes the whole trial spring off (slip =
// |xi_trial|), the lammps rule leaves spring plus damping at zero, xi = -(c_t/k_t) v_t, and its
// slip is |f_t,trial| / k_t.
TEST(SlipAccumulator, OpeningContactHasAZeroCap) {
  const Vec3 n{0, 0, 1}, vrel{0.01, 0, 0.5};  // separating: v_n = 0.5 > k_n delta / c_n = 0.02
  for (const CoulombRule r : {CoulombRule::spring, CoulombRule::lammps}) {
    ContactParams p = rule_params(r, 0.5);
    p.cn = 0.5;
    Vec3 xi{0.003, 0, 0};
    const double dt = 0.01;
    const Vec3 trial = xi + dt * Vec3{vrel.x, 0, 0};
    const ContactForce f = contact_force(p, n, 0.01, vrel, xi, dt);
    EXPECT_EQ(norm(f.fn), 0.0);
    EXPECT_TRUE(f.opening);
    EXPECT_TRUE(f.sliding);
    EXPECT_EQ(norm(f.ft), 0.0);
    if (r == CoulombRule::spring) {
      EXPECT_EQ(norm(xi), 0.0);
      EXPECT_NEAR(f.slip, norm(trial), 1e-17);
    } else {
      EXPECT_NEAR(xi.x, -(p.ct / p.kt) * vrel.x, 1e-17);
      EXPECT_NEAR(f.slip, norm(-p.kt * trial - p.ct * Vec3{vrel.x, 0, 0}) / p.kt, 1e-16);
    }
  }
}

// Random trial states against each rule's definition (tolerances 1e-14 relative):
//  spring: k_t|xi| <= mu|f_n| after the step, xi parallel to the trial spring, shortened by slip;
//          f_t = -k_t xi - c_t v_t unless that exceeds the cap, then scaled onto it.
//  lammps: |f_t| <= mu|f_n|; when capped, |f_t| = mu|f_n| and spring plus damping equal it,
//          -k_t xi - c_t v_t = f_t; slip = (|f_t,trial| - mu|f_n|)/k_t = |xi_trial - xi|.
TEST(CoulombRule, BothRulesMeetTheirDefinitions) {
  unsigned seed = 12345;
  const auto uni = [&seed]() {
    seed = seed * 1103515245u + 12345u;
    return (static_cast<double>((seed >> 8) & 0xffff) / 65535.0) * 2.0 - 1.0;
  };
  int capped[2] = {0, 0}, kinds = 0;
  for (int k = 0; k < 4000; ++k) {
    const Vec3 n{0, 0, 1};
    const Vec3 vrel{0.05 * uni(), 0.05 * uni(), 0.01 * uni()};
    const Vec3 xi0{0.05 * uni(), 0.05 * uni(), 0.0};
    const double delta = 0.01 * (1.0 + uni());
    for (const CoulombRule r : {CoulombRule::spring, CoulombRule::lammps}) {
      ContactParams p = rule_params(r, 0.5);
      p.cn = 0.5;
      Vec3 xi = xi0;
      const double dt = 0.01;
      const Vec3 vt{vrel.x, vrel.y, 0};
      const Vec3 trial = xi0 + dt * vt;
      const ContactForce f = contact_force(p, n, delta, vrel, xi, dt);
      const double cap = p.mu * norm(f.fn);
      const double tol = 1e-14 * (cap + p.kt * norm(trial) + p.ct * norm(vt));
      EXPECT_LE(norm(f.ft), cap + tol);
      EXPECT_NEAR(f.slip, norm(trial - xi), 1e-14 * (norm(trial) + f.slip) + 1e-30);
      EXPECT_EQ(f.spring_cap, p.kt * norm(trial) > cap);
      if (r == CoulombRule::spring) {
        EXPECT_LE(p.kt * norm(xi), cap + tol);
        EXPECT_NEAR(dot(xi, trial), norm(xi) * norm(trial), 1e-14 * norm2(trial) + 1e-30);  // parallel
        const Vec3 raw = -p.kt * xi - p.ct * vt;
        if (norm(raw) <= cap) {
          EXPECT_NEAR(norm(f.ft - raw), 0.0, tol);
        } else {
          EXPECT_NEAR(norm(f.ft), cap, tol);
          EXPECT_NEAR(norm(f.ft - (cap / norm(raw)) * raw), 0.0, tol);
        }
        kinds += f.sliding && !f.spring_cap;
      } else {
        const Vec3 raw = -p.kt * trial - p.ct * vt;
        if (f.sliding) {
          ++capped[1];
          EXPECT_NEAR(norm(f.ft), cap, tol);
          EXPECT_NEAR(norm(-p.kt * xi - p.ct * vt - f.ft), 0.0, tol);
          EXPECT_NEAR(f.slip, (norm(raw) - cap) / p.kt, 1e-14 * (norm(trial) + f.slip) + 1e-30);
        } else {
          EXPECT_NEAR(norm(f.ft - raw), 0.0, tol);
          EXPECT_EQ(f.slip, 0.0);
        }
      }
      capped[0] += r == CoulombRule::spring && f.sliding;
    }
  }
  EXPECT_GT(capped[0], 400);  // the sample reaches the cap under both rules
  EXPECT_GT(capped[1], 400);
  EXPECT_GT(kinds, 20);  // and has damping-over-cap contacts under the spring rule
}
