#pragma once
// Closest points between two rod backbones (line segments). This decides where a contact
// force acts, so it must be exact and continuous: see tests/test_geometry.cpp.
#include <cmath>

#include "core/vec3.hpp"

namespace rodpile {

/// Result of a backbone-backbone query. Segment k is c_k + s u_k with s in [-h_k, h_k].
struct SegmentClosest {
  double s1 = 0;          ///< arclength of the closest point on segment 1, from its centre [d]
  double s2 = 0;          ///< same on segment 2 [d]
  Vec3 r;                 ///< p1 - p2: from the closest point on 2 to the one on 1 [d]
  double dist2 = 0;       ///< |r|^2 [d^2]
  bool parallel = false;  ///< a whole stretch of closest pairs existed; s1, s2 are its midpoint
};

/// Half-width of the near-parallel blending window, as sin(angle between the axes) [rad].
/// For sin(theta) >= kParallelBlendSin the result is the exact (unique) minimiser. Below it,
/// s1, s2 are blended with smoothstep weight w = x^2 (3 - 2x), x = sin(theta)/kParallelBlendSin,
/// between the exact minimiser (weight w) and the midpoint of the overlap of the two axial
/// projections (weight 1 - w); at theta = 0 they are exactly that midpoint. r and dist2 always
/// stay those of the exact minimum (so the overlap is exact), hence inside the window
/// |(c1 + s1 u1) - (c2 + s2 u2) - r| <= kParallelBlendSin * (2 h1 + 2 h2 + |c2 - c1|) (tested).
/// The along-rod change of the gap inside the window is at most ~1e-6 L, i.e. 1e-4 d at l/d = 100,
/// so the shared stretch is a line contact to that accuracy and its midpoint is the natural point.
inline constexpr double kParallelBlendSin = 1e-6;

/// Closest points of segments (c1, u1, h1) and (c2, u2, h2). u1, u2 are unit vectors, h >= 0
/// half-lengths (h = 0 is a point). c2 must already be the periodic image nearest to c1.
/// For (anti)parallel segments with overlapping projections the midpoint of the shared stretch
/// is returned, and the result blends continuously into the skew solution as they tilt
/// (see kParallelBlendSin). `parallel` is set when sin(theta) < kParallelBlendSin and the
/// projections overlap over a positive length (> 1e-12 d) on both axes.
/// No allocation, no trig; one sqrt only inside the blending window.
/// Inline: it is the innermost call of the force loop, where a call costs ~10% of a rod step.
inline SegmentClosest closest_points(const Vec3& c1, const Vec3& u1, double h1, const Vec3& c2,
                                     const Vec3& u2, double h2);

namespace detail {

inline double clamp_to(double x, double h) { return x < -h ? -h : (x > h ? h : x); }

/// Inputs of the near-parallel blend, computed by closest_points (see segment_distance.cpp).
struct NearParallel {
  Vec3 u1, u2, d;                   // axes, c2 - c1
  double h1, h2, c, e1, e2, sigma;  // half-lengths, u1.u2, d.u1, d.u2, sign(c)
  double nn, s, t;                  // |u1 x u2|^2, exact minimiser (valid when skew)
  bool skew;
};

/// The rare branch sin(theta) < kParallelBlendSin, out of line (segment_distance.cpp).
SegmentClosest closest_points_near_parallel(const NearParallel& in);

}  // namespace detail

// Closest points of two segments p1(s) = c1 + s u1, p2(t) = c2 + t u2, s in [-h1, h1],
// t in [-h2, h2]. With d = c2 - c1, c = u1.u2, e1 = d.u1, e2 = d.u2 the squared distance
//   f(s, t) = |s u1 - t u2 - d|^2
// is a convex quadratic; df/ds = 0 <=> s = e1 + c t, df/dt = 0 <=> t = c s - e2.
//
// Exact part (unique minimiser for non-parallel axes):
//  1. line-line parameter s* = ((d x u2).n) / |n|^2 with n = u1 x u2. n is evaluated as
//     u1 x (u2 - sigma u1), sigma = sign(c): the difference of nearly equal unit vectors is exact
//     (Sterbenz), so n keeps full relative accuracy even when |n| ~ 1e-8, and s* is accurate to
//     ~eps |d| / |n|. The error that remains only moves s* along the flat valley of f, which changes f
//     by at most ~(eps |d|)^2 + 4 h eps |gap|: far below 1e-12 d.
//  2. clamp s* to [-h1, h1], set t to the minimiser for that s; if t leaves [-h2, h2], clamp it and
//     re-minimise s for that t (clamped). The final pair satisfies the KKT conditions of the box.
//  r and dist2 are always evaluated at this pair, so the distance is exact.
inline SegmentClosest closest_points(const Vec3& c1, const Vec3& u1, double h1, const Vec3& c2,
                                     const Vec3& u2, double h2) {
  using detail::clamp_to;
  const Vec3 d = c2 - c1;
  const double c = dot(u1, u2);
  const double e1 = dot(d, u1);
  const double e2 = dot(d, u2);
  const double sigma = c >= 0 ? 1.0 : -1.0;
  const Vec3 n = cross(u1, u2 - sigma * u1);
  const double nn = norm2(n);

  double s = 0, t = 0;
  const bool skew = nn > 1e-300;
  if (skew) {
    s = clamp_to(dot(cross(d, u2), n) / nn, h1);
    t = c * s - e2;
    if (t > h2) {
      t = h2;
      s = clamp_to(e1 + c * h2, h1);
    } else if (t < -h2) {
      t = -h2;
      s = clamp_to(e1 - c * h2, h1);
    }
  }
  if (nn < kParallelBlendSin * kParallelBlendSin) [[unlikely]]
    return detail::closest_points_near_parallel({u1, u2, d, h1, h2, c, e1, e2, sigma, nn, s, t, skew});
  SegmentClosest out;
  out.s1 = s;
  out.s2 = t;
  out.r = s * u1 - t * u2 - d;
  out.dist2 = norm2(out.r);
  return out;
}

/// Cheap necessary condition (fast reject) for the backbones to come within `reach` of each
/// other: |c1 - c2| <= h1 + h2 + reach. Use it before closest_points in the force loop.
inline bool backbones_may_be_within(const Vec3& c1, double h1, const Vec3& c2, double h2, double reach) {
  const double lim = h1 + h2 + reach;
  return norm2(c2 - c1) <= lim * lim;
}

/// True when the closest point at arclength s of a backbone with half-length h lies at an end
/// (|s| >= h - tol). A sphere (h = 0) always counts as an end.
inline bool at_backbone_end(double s, double h, double tol = 1e-9) { return s >= h - tol || s <= -h + tol; }

}  // namespace rodpile
