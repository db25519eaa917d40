#include "geometry/segment_distance.hpp"

// The near-parallel part of closest_points (the exact part is inline in the header): for
// sin(theta) = |n| < kParallelBlendSin the returned s1, s2 are blended with the midpoint of the
// overlap of the axial projections (see the header). The midpoint is clamped to the segment, so for
// non-overlapping projections it is the pair of facing ends, which is also the exact solution
// there, and the blend is continuous across "overlap -> no overlap". Exactly parallel axes
// (|n|^2 below 1e-300) use the midpoint pair for everything.

namespace rodpile::detail {

SegmentClosest closest_points_near_parallel(const NearParallel& in) {
  const double h1 = in.h1, h2 = in.h2, e1 = in.e1, e2 = in.e2;
  // Midpoints of the overlaps of [-h1, h1] with the projection of segment 2 on axis 1, and of
  // [-h2, h2] with the projection of segment 1 on axis 2 (symmetric under 1 <-> 2).
  const double ac = in.sigma * in.c;  // |c|
  const double lo1 = e1 - ac * h2 > -h1 ? e1 - ac * h2 : -h1;
  const double hi1 = e1 + ac * h2 < h1 ? e1 + ac * h2 : h1;
  const double lo2 = -e2 - ac * h1 > -h2 ? -e2 - ac * h1 : -h2;
  const double hi2 = -e2 + ac * h1 < h2 ? -e2 + ac * h1 : h2;
  const double sm = clamp_to(0.5 * (lo1 + hi1), h1);
  const double tm = clamp_to(0.5 * (lo2 + hi2), h2);
  SegmentClosest out;
  out.parallel = hi1 - lo1 > 1e-12 && hi2 - lo2 > 1e-12;
  if (in.skew) {
    out.r = in.s * in.u1 - in.t * in.u2 - in.d;
    const double x = std::sqrt(in.nn) * (1.0 / kParallelBlendSin);
    const double w = x * x * (3.0 - 2.0 * x);
    out.s1 = sm + w * (in.s - sm);
    out.s2 = tm + w * (in.t - tm);
  } else {
    out.s1 = sm;
    out.s2 = tm;
    out.r = sm * in.u1 - tm * in.u2 - in.d;
  }
  out.dist2 = norm2(out.r);
  return out;
}

}  // namespace rodpile::detail
