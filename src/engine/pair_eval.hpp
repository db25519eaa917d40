#pragma once
// One rod pair's geometry and contact law, scalar: the reference that the four-lane kernel
// (engine/pair_batch.hpp) reproduces bit for bit, and the path its rare lanes fall back to.
#include "core/always_inline.hpp"
#include "core/box.hpp"
#include "core/state.hpp"
#include "geometry/segment_distance.hpp"
#include "physics/contact_law.hpp"
#include "physics/rigid_body.hpp"

namespace rodpile::pair {

/// Normal of backbones that cross (r = 0), where r/|r| is undefined: the direction normal to both
/// axes, oriented along the centre separation. Out of line (pair_batch.cpp): it (almost) never runs.
Vec3 crossing_normal(const Vec3& ui, const Vec3& uj, const Vec3& dcom);

/// Below this distance of the closest backbone points [d] the normal r/|r| is not used.
inline constexpr double kCrossingDist = 1e-12;

/// Unit contact normal from j to i (r = p_i - p_j of the closest backbone points, dist = |r|).
inline Vec3 contact_normal(const Vec3& r, double dist, const Vec3& ui, const Vec3& uj, const Vec3& dcom) {
  if (dist > kCrossingDist) [[likely]]
    return r / dist;
  return crossing_normal(ui, uj, dcom);
}

struct PairEval {
  bool touching = false;
  double overlap = 0;
  Vec3 n, point, f, ti, tj;
  double si = 0, sj = 0;
  ContactForce cf;
};

/// What the pair loop needs of one rod, gathered once per force evaluation into one contiguous
/// record (one or two cache lines per rod instead of four arrays, and the axis and angular
/// velocity are computed once per rod instead of once per pair).
/// Aligned to 32 bytes and 12 doubles long, so the four-lane kernel loads it as three aligned
/// 256-bit rows (x.x x.y x.z u.x | u.y u.z v.x v.y | v.z w.x w.y w.z).
struct alignas(32) RodKin {
  Vec3 x, u, v, w;  // centre [d], axis, velocity [d/tau], angular velocity [1/tau]
};
static_assert(sizeof(RodKin) == 96);

inline RodKin rod_kin(const State& st, std::size_t i) {
  const Vec3 u = st.axis(i);
  return {st.pos[i], u, st.vel[i], omega_from_angmom(st.shape, u, st.angmom[i])};
}

/// Minimum image with the reciprocal box lengths precomputed and open axes skipped. It picks the
/// same image as Box::minimum_image except when a separation is within one rounding of exactly half
/// a box length, where both images are L/2 >= l + d + skin apart: no contact either way.
struct MinImage {
  bool p[3];
  double len[3], inv[3];
  explicit MinImage(const Box& b) {
    for (int k = 0; k < 3; ++k) {
      p[k] = b.periodic[k];
      len[k] = b.length(k);
      inv[k] = 1.0 / len[k];
    }
  }
  Vec3 operator()(Vec3 d) const {
    if (p[0]) d.x -= len[0] * nearest_int(d.x * inv[0]);
    if (p[1]) d.y -= len[1] * nearest_int(d.y * inv[1]);
    if (p[2]) d.z -= len[2] * nearest_int(d.z * inv[2]);
    return d;
  }
};

/// Cheap reject: backbones (half-length h) whose centres are l + d = 2h + d or more apart cannot
/// touch. The pair loop applies it before staging a pair, eval_pair on its own.
inline bool out_of_reach(const Vec3& dcom, double h, double d) {
  const double reach = 2.0 * h + d;
  return norm2(dcom) >= reach * reach;
}

/// Geometry + law for one rod pair, dcom = mi(a.x - b.x) the minimum-image centre separation.
/// xi is advanced by dt (0: evaluate only). Forced inline: as a call, its result travels through
/// memory and the pair loop ran 1.3x slower (GCC 12 stopped inlining it once the loop body grew).
RODPILE_ALWAYS_INLINE PairEval eval_pair(const RodKin& a, const RodKin& b, const Vec3& dcom, double h,
                                         double d, const ContactParams& p, Vec3& xi, double dt) {
  PairEval e;
  if (out_of_reach(dcom, h, d)) return e;
  const Vec3 cj = a.x - dcom;  // image of j nearest to i
  SegmentClosest sc;
  if (h == 0.0) {
    // Spheres: the closest points are the centres. Same arithmetic as closest_points' result
    // for h = 0 (r = -(c2 - c1)), without its call and its skew/parallel analysis.
    sc.r = -(cj - a.x);
    sc.dist2 = norm2(sc.r);
  } else {
    sc = closest_points(a.x, a.u, h, cj, b.u, h);
  }
  if (sc.dist2 >= d * d) return e;
  e.touching = true;
  const double dist = std::sqrt(sc.dist2);
  e.n = contact_normal(sc.r, dist, a.u, b.u, dcom);
  e.overlap = d - dist;
  e.si = sc.s1;
  e.sj = sc.s2;
  const Vec3 pi = a.x + sc.s1 * a.u;
  e.point = pi - (0.5 * d - 0.5 * e.overlap) * e.n;
  const Vec3 ai = e.point - a.x;
  const Vec3 aj = e.point - cj;
  const Vec3 vrel = (a.v + cross(a.w, ai)) - (b.v + cross(b.w, aj));
  e.cf = contact_force(p, e.n, e.overlap, vrel, xi, dt);
  e.f = e.cf.fn + e.cf.ft;
  const Vec3 roll = rolling_torque(p.gamma, a.w, b.w);
  e.ti = cross(ai, e.f) + roll;
  e.tj = -cross(aj, e.f) - roll;
  return e;
}

RODPILE_ALWAYS_INLINE PairEval eval_pair(const RodKin& a, const RodKin& b, double h, double d,
                                         const MinImage& mi, const ContactParams& p, Vec3& xi, double dt) {
  return eval_pair(a, b, mi(a.x - b.x), h, d, p, xi, dt);
}

inline PairEval eval_pair(const State& st, const ContactParams& p, int i, int j, Vec3& xi, double dt) {
  return eval_pair(rod_kin(st, i), rod_kin(st, j), st.shape.half_length(), st.shape.diameter,
                   MinImage(st.box), p, xi, dt);
}

}  // namespace rodpile::pair
