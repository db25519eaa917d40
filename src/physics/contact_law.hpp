#pragma once
// The paper's contact law, eqs. (1)-(3), as small pure functions. Sign convention (the seed's
// eq. (1) has a sign slip, see docs/model.md): the force on i is +k_n delta n with n the unit
// normal pointing from j to i, so the spring is repulsive; damping opposes the relative velocity.
#include <cmath>
#include <cstdint>
#include <string_view>

#include "core/always_inline.hpp"
#include "core/vec3.hpp"

namespace rodpile {

/// What the Coulomb cap does to the tangential spring once |f_t| would exceed mu |f_n|.
///  spring: the spring alone is shortened along itself to k_t |xi| = mu |f_n|, and the total
///          (spring + damping) is capped at mu |f_n| (rodpile's rule since the start).
///  lammps: only the total is tested; when |f_t| = |-k_t xi - c_t v_t| > mu |f_n| the total is
///          scaled onto the cap and the spring set so that spring plus damping equals it,
///          xi = r (xi + (c_t/k_t) v_t) - (c_t/k_t) v_t with r = mu |f_n| / |f_t| (LAMMPS
///          pair gran/hooke/history; its meff*gamma_t is our c_t). Needs k_t > 0.
enum class CoulombRule : std::uint8_t { spring, lammps };

/// The config's name of a rule ("spring", "lammps"); anything else is spring (the config rejects it).
inline CoulombRule coulomb_rule_named(std::string_view name) {
  return name == "lammps" ? CoulombRule::lammps : CoulombRule::spring;
}

/// Parameters of one contact law (rod-rod or rod-floor). Units: d = 1, k_n = 1, m = 1.
struct ContactParams {
  double kn = 1.0;          ///< normal stiffness [k_n]
  double kt = 2.0 / 7.0;    ///< tangential stiffness [k_n]
  double cn = 0.5;          ///< normal damping [sqrt(m k_n)]
  double ct = 0.5;          ///< tangential damping [sqrt(m k_n)]
  double mu = 0.1;          ///< Coulomb friction coefficient
  double gamma = 0.01;      ///< rolling+twisting viscosity, torque -gamma (w_i - w_j) [k_n d^2 tau]
  bool clip_normal = true;  ///< no attractive normal force: |f_n| = max(0, k_n delta - c_n v_n)
  CoulombRule coulomb = CoulombRule::spring;  ///< what the cap does to the spring
  bool operator==(const ContactParams&) const = default;
};

struct ContactForce {
  Vec3 fn;                  ///< normal force on i
  Vec3 ft;                  ///< tangential force on i
  bool sliding = false;     ///< the Coulomb cap was active (the force or the spring was scaled)
  bool spring_cap = false;  ///< the trial spring alone exceeded the cap, k_t |xi_trial| > mu |f_n|
  bool opening = false;     ///< f_n <= 0 (the clipped normal force of a separating contact): zero cap
  double slip = 0;          ///< tangential displacement the cap removed from the spring this
                            ///< step, |xi_trial - xi| = (excess over the cap) / k_t [d]
};

/// Rotate the stored tangential spring into the plane normal to n, keeping its length, so a
/// turning contact neither creates nor destroys elastic energy. n must be a unit vector.
inline Vec3 project_history(const Vec3& xi, const Vec3& n) {
  const double x2 = norm2(xi);
  if (x2 == 0.0) return xi;
  const Vec3 p = xi - dot(xi, n) * n;
  const double p2 = norm2(p);
  if (p2 <= 1e-24 * x2) return Vec3{};  // spring parallel to the new normal: nothing tangential left
  return p * std::sqrt(x2 / p2);
}

/// The number type's operations that the law needs, for double (the scalar reference); the
/// engine's SIMD lanes have their own (engine/pair_batch.cpp, LaneNum). S: a double as the type;
/// sel(m, a, b): a where m holds, else b.
struct ScalarNum {
  static double S(double x) { return x; }
  static double sqrt(double x) { return std::sqrt(x); }
  static double fabs(double x) { return std::fabs(x); }
  static double sel(bool m, double a, double b) { return m ? a : b; }
  static Vec3 sel(bool m, const Vec3& a, const Vec3& b) { return m ? a : b; }
};

/// What the law gives for one contact (or one lane of each), on the number type F with its
/// 3-vector V and mask M (double, Vec3 and bool for ScalarNum).
template <class F, class V, class M>
struct LawOut {
  V fn, ft;      ///< normal and tangential force on i
  V xi;          ///< the advanced, capped spring
  F fn_mag;      ///< signed normal force k_n delta - c_n v_n (clipped at 0 with clip_normal)
  F slip;        ///< the length the cap took off the trial spring [d]
  M sliding;     ///< the cap was active
  M spring_cap;  ///< the trial spring alone exceeded the cap
  M opening;     ///< f_n <= 0
};

/// Eqs. (1)-(2) written once, for any number type: the scalar reference (contact_force below)
/// and the engine's lanes (pair_batch.cpp) call this, so every lane is the scalar's bits. The
/// branches of the scalar law are selects (both sides computed, the chosen one kept); NaN
/// compares the same way in both. Arguments as contact_force's; xi is the stored spring. Always
/// inlined: the lanes' variants are compiled per instruction set (target attributes).
template <class Num, class F, class V>
RODPILE_ALWAYS_INLINE auto contact_law(const ContactParams& p, const V& n, const F& overlap, const V& vrel,
                                       V xi, double dt) {
  using M = decltype(F{} < F{});
  LawOut<F, V, M> o;
  const F zero = Num::S(0.0);
  const F vn = dot(vrel, n);
  const V vt = vrel - vn * n;
  F fn_mag = Num::S(p.kn) * overlap - Num::S(p.cn) * vn;
  if (p.clip_normal) fn_mag = Num::sel(fn_mag < zero, zero, fn_mag);
  o.fn_mag = fn_mag;
  o.fn = fn_mag * n;
  o.opening = fn_mag <= zero;
  {  // project_history(xi, n)
    const F x2 = norm2(xi);
    const V pr = xi - dot(xi, n) * n;
    const F p2 = norm2(pr);
    const V z{zero, zero, zero};
    xi = Num::sel(x2 == zero, xi, Num::sel(p2 <= Num::S(1e-24) * x2, z, Num::sqrt(x2 / p2) * pr));
  }
  xi = xi + Num::S(dt) * vt;
  const F cap = Num::S(p.mu) * Num::fabs(fn_mag);
  const F spring2 = Num::S(p.kt * p.kt) * norm2(xi);
  o.spring_cap = spring2 > cap * cap;
  if (p.coulomb == CoulombRule::lammps) {
    V ft = Num::S(-p.kt) * xi - Num::S(p.ct) * vt;
    const F ft2 = norm2(ft);
    o.sliding = ft2 > cap * cap;
    const F mag = Num::sqrt(ft2);
    const F scale = cap / mag;
    const V damp = Num::S(p.ct / p.kt) * vt;
    xi = Num::sel(o.sliding, scale * (xi + damp) - damp, xi);
    o.ft = Num::sel(o.sliding, scale * ft, ft);
    o.slip = Num::sel(o.sliding, (mag - cap) / Num::S(p.kt), zero);
  } else {
    const F mag = Num::sqrt(spring2);
    xi = Num::sel(o.spring_cap, (cap / mag) * xi, xi);
    o.slip = Num::sel(o.spring_cap, (mag - cap) / Num::S(p.kt), zero);
    V ft = Num::S(-p.kt) * xi - Num::S(p.ct) * vt;
    const F ft2 = norm2(ft);
    const M slide2 = ft2 > cap * cap;
    o.ft = Num::sel(slide2, (cap / Num::sqrt(ft2)) * ft, ft);
    o.sliding = o.spring_cap | slide2;
  }
  o.xi = xi;
  return o;
}

/// Force on i of one contact, eqs. (1)-(2), and the update of the history spring xi.
///  n       unit normal from j to i
///  overlap delta = d_ij - r_ij > 0 [d]
///  vrel    velocity of i's material point at the contact minus j's [d/tau]
///  xi      tangential spring [d], updated in place: projected and advanced by v_t dt (the
///          trial spring), then capped by p.coulomb. Rule spring: when k_t |xi| exceeds
///          mu |f_n| it is shrunk along itself to k_t |xi| = mu |f_n| (only ever shortened, never
///          stretched, so the contact is passive: the work it does on the relative motion never
///          exceeds the energy it stored, see the tests), and the total f_t (spring + damping) is
///          then capped at mu |f_n| as well. Rule lammps: see CoulombRule.
///  dt      time step [tau]; 0 evaluates without advancing the spring
/// slip is the length the cap took off the trial spring: (k_t |xi_trial| - mu |f_n|)/k_t for the
/// spring rule, (|f_t,trial| - mu |f_n|)/k_t for the lammps rule (|xi_trial - xi| in both).
inline ContactForce contact_force(const ContactParams& p, const Vec3& n, double overlap, const Vec3& vrel,
                                  Vec3& xi, double dt) {
  const auto o = contact_law<ScalarNum>(p, n, overlap, vrel, xi, dt);
  xi = o.xi;
  ContactForce out;
  out.fn = o.fn;
  out.ft = o.ft;
  out.sliding = o.sliding;
  out.spring_cap = o.spring_cap;
  out.opening = o.opening;
  out.slip = o.slip;
  return out;
}

/// Viscous rolling + twisting torque on i, eq. (3) with gamma_t = gamma_r = gamma; j gets minus it.
inline Vec3 rolling_torque(double gamma, const Vec3& wi, const Vec3& wj) { return -gamma * (wi - wj); }

/// Elastic energy stored in one contact, k_n delta^2/2 + k_t |xi|^2/2 [k_n d^2].
inline double contact_energy(const ContactParams& p, double overlap, const Vec3& xi) {
  return 0.5 * p.kn * overlap * overlap + 0.5 * p.kt * norm2(xi);
}

}  // namespace rodpile
