#pragma once
// The paper's contact law, eqs. (1)-(3), as small pure functions. Sign convention (the seed's
// eq. (1) has a sign slip, see docs/model.md): the force on i is +k_n delta n with n the unit
// normal pointing from j to i, so the spring is repulsive; damping opposes the relative velocity.
#include <cmath>
#include <cstdint>
#include <string_view>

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
  const double vn = dot(vrel, n);
  const Vec3 vt = vrel - vn * n;
  double fn_mag = p.kn * overlap - p.cn * vn;
  if (p.clip_normal && fn_mag < 0.0) fn_mag = 0.0;
  ContactForce out;
  out.fn = fn_mag * n;
  out.opening = fn_mag <= 0.0;
  xi = project_history(xi, n) + dt * vt;
  const double cap = p.mu * std::fabs(fn_mag);
  const double spring2 = p.kt * p.kt * norm2(xi);
  out.spring_cap = spring2 > cap * cap;
  if (p.coulomb == CoulombRule::lammps) {
    out.ft = -p.kt * xi - p.ct * vt;
    const double ft2 = norm2(out.ft);
    if (ft2 > cap * cap) {
      out.sliding = true;
      const double mag = std::sqrt(ft2);
      const double r = cap / mag;
      const Vec3 damp = (p.ct / p.kt) * vt;
      xi = r * (xi + damp) - damp;
      out.ft = r * out.ft;
      out.slip = (mag - cap) / p.kt;
    }
    return out;
  }
  if (out.spring_cap) {
    out.sliding = true;
    const double mag = std::sqrt(spring2);
    xi = (cap / mag) * xi;
    out.slip = (mag - cap) / p.kt;
  }
  out.ft = -p.kt * xi - p.ct * vt;
  const double ft2 = norm2(out.ft);
  if (ft2 > cap * cap) {
    out.sliding = true;
    out.ft = out.ft * (cap / std::sqrt(ft2));
  }
  return out;
}

/// Viscous rolling + twisting torque on i, eq. (3) with gamma_t = gamma_r = gamma; j gets minus it.
inline Vec3 rolling_torque(double gamma, const Vec3& wi, const Vec3& wj) { return -gamma * (wi - wj); }

/// Elastic energy stored in one contact, k_n delta^2/2 + k_t |xi|^2/2 [k_n d^2].
inline double contact_energy(const ContactParams& p, double overlap, const Vec3& xi) {
  return 0.5 * p.kn * overlap * overlap + 0.5 * p.kt * norm2(xi);
}

}  // namespace rodpile
