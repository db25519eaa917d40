#include "engine/pair_batch.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string_view>

#include "core/simd.hpp"
#include "engine/lanes.hpp"

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"  // vectors by value between inlined helpers
#endif

namespace rodpile::pair {

Vec3 crossing_normal(const Vec3& ui, const Vec3& uj, const Vec3& dcom) {
  Vec3 n = cross(ui, uj);
  double nn = norm(n);
  if (nn < 1e-12) {  // parallel and touching along a line: use the COM separation normal to the axis
    n = dcom - dot(dcom, ui) * ui;
    nn = norm(n);
    if (nn < 1e-12) {  // coincident: any direction normal to the axis
      n = std::fabs(ui.x) < 0.9 ? cross(ui, Vec3{1, 0, 0}) : cross(ui, Vec3{0, 1, 0});
      nn = norm(n);
    }
  }
  n = n / nn;
  return dot(n, dcom) < 0.0 ? -n : n;
}

namespace {

using lanes::min_image;
using lanes::transpose;
using simd::f64x4;
using simd::m64x4;
using simd::select;
using simd::splat;
using simd::V3;

/// The records of four rods, as lanes: three aligned row loads per rod, three transposes.
struct Recs {
  V3 x, u, v, w;
};
RODPILE_ALWAYS_INLINE Recs load_recs(const RodKin* kin, const std::int32_t* idx) {
  f64x4 c[3][4];
  for (int row = 0; row < 3; ++row) {
    f64x4 r[4];
    for (int l = 0; l < 4; ++l) r[l] = simd::load(&kin[idx[l]].x.x + 4 * row);
    transpose(r, c[row]);
  }
  return {{c[0][0], c[0][1], c[0][2]},
          {c[0][3], c[1][0], c[1][1]},
          {c[1][2], c[1][3], c[2][0]},
          {c[2][1], c[2][2], c[2][3]}};
}

/// detail::clamp_to, lane by lane: x < -h ? -h : (x > h ? h : x).
RODPILE_ALWAYS_INLINE f64x4 clamp_to(f64x4 x, f64x4 h, f64x4 minus_h) {
  return select(x < minus_h, minus_h, select(x > h, h, x));
}

/// The scalar path for one lane: eval_pair and the stores it implies.
void scalar_lane(PairBatch& b, int k, const PairArrays& a, const MinImage& mi, const ContactParams& p,
                 double h, double d, double dt) {
  const std::int32_t q = b.q[k];
  ++b.scalar;
  PairData& pd = a.pdat[q];
  const PairEval e = eval_pair(a.kin[b.i[k]], a.kin[b.j[k]], h, d, mi, p, pd.xi, dt);
  if (!e.touching) {
    open_pair(a, q);
    return;
  }
  pd.overlap = e.overlap;
  a.pact[q] = e.cf.sliding ? kInContact | kSliding : kInContact;
  a.gout[a.epos[q].i] = {e.f, e.ti};
  a.gout[a.epos[q].j] = {-e.f, e.tj};
  b.worst = std::max(b.worst, e.overlap);
}

/// Lanes k .. k+3 (those below b.m are stored). Each line is the scalar line of MinImage,
/// out_of_reach, closest_points, eval_pair, contact_force or project_history it copies, with
/// its branches turned into selects (both sides computed, the scalar code's side kept); NaN
/// compares the same way in both.
template <bool kSphere, bool kAvx>
RODPILE_ALWAYS_INLINE void four_lanes(PairBatch& b, int k, const PairArrays& a, const MinImage& mi,
                                      const ContactParams& p, double h, double d, double dt) {
  const f64x4 zero = splat(0.0);
  const Recs ri = load_recs(a.kin, b.i + k), rj = load_recs(a.kin, b.j + k);
  const V3 ax = ri.x, au = ri.u;
  const V3 dcom = min_image(mi, ax - rj.x);
  const double reach = 2.0 * h + d;
  const m64x4 far = norm2(dcom) >= splat(reach * reach);  // out_of_reach
  const V3 cj = ax - dcom;
  V3 r;
  f64x4 s1;
  m64x4 special = zero < zero;  // all false
  if constexpr (kSphere) {
    r = -(cj - ax);
    s1 = zero;
  } else {
    // closest_points(ax, au, h, cj, bu, h)
    const V3 u2 = rj.u;
    const V3 dd = cj - ax;
    const f64x4 c = dot(au, u2), e1 = dot(dd, au), e2 = dot(dd, u2);
    const f64x4 sigma = select(c >= zero, splat(1.0), splat(-1.0));
    const V3 n = cross(au, u2 - sigma * au);
    const f64x4 nn = norm2(n);
    // Near-parallel (and non-skew, nn <= 1e-300) lanes within reach: the scalar blend.
    special = ~far & (nn < splat(kParallelBlendSin * kParallelBlendSin));
    const f64x4 hv = splat(h), mh = splat(-h);
    f64x4 s = clamp_to(dot(cross(dd, u2), n) / nn, hv, mh);
    f64x4 t = c * s - e2;
    const m64x4 above = t > hv, below = t < mh;
    s = select(above, clamp_to(e1 + c * hv, hv, mh), select(below, clamp_to(e1 - c * hv, hv, mh), s));
    t = select(above, hv, select(below, mh, t));
    s1 = s;
    r = s * au - t * u2 - dd;
  }
  const f64x4 dist2 = norm2(r);
  const m64x4 touching = ~far & ~(dist2 >= splat(d * d));  // as `if (dist2 >= d * d) return`: NaN touches
  const f64x4 dist = lanes::sqrt<kAvx>(dist2);
  special |= touching & ~(dist > splat(kCrossingDist));  // crossing backbones: crossing_normal
  const V3 n = r / dist;
  const f64x4 overlap = splat(d) - dist;
  const V3 pi = ax + s1 * au;
  const V3 point = pi - (splat(0.5 * d) - splat(0.5) * overlap) * n;
  const V3 ai = point - ax;
  const V3 aj = point - cj;
  const V3 aw = ri.w, bw = rj.w;
  const V3 vrel = (ri.v + cross(aw, ai)) - (rj.v + cross(bw, aj));
  // contact_force(p, n, overlap, vrel, xi, dt)
  const f64x4 vn = dot(vrel, n);
  const V3 vt = vrel - vn * n;
  f64x4 fn_mag = splat(p.kn) * overlap - splat(p.cn) * vn;
  if (p.clip_normal) fn_mag = select(fn_mag < zero, zero, fn_mag);
  const V3 fn = fn_mag * n;
  V3 xi;
  {  // the springs: row loads of the four pair records, transposed (the fourth column is the overlap)
    f64x4 rows[4], cols[4];
    for (int l = 0; l < 4; ++l) rows[l] = simd::load(&a.pdat[b.q[k + l]].xi.x);
    transpose(rows, cols);
    xi = {cols[0], cols[1], cols[2]};
  }
  {  // project_history(xi, n)
    const f64x4 x2 = norm2(xi);
    const V3 pr = xi - dot(xi, n) * n;
    const f64x4 p2 = norm2(pr);
    const V3 z{zero, zero, zero};
    xi = select(x2 == zero, xi, select(p2 <= splat(1e-24) * x2, z, lanes::sqrt<kAvx>(x2 / p2) * pr));
  }
  xi = xi + splat(dt) * vt;
  const f64x4 cap = splat(p.mu) * simd::fabs(fn_mag);
  const f64x4 spring2 = splat(p.kt * p.kt) * norm2(xi);
  const m64x4 slide1 = spring2 > cap * cap;
  xi = select(slide1, (cap / lanes::sqrt<kAvx>(spring2)) * xi, xi);
  V3 ft = splat(-p.kt) * xi - splat(p.ct) * vt;
  const f64x4 ft2 = norm2(ft);
  const m64x4 slide2 = ft2 > cap * cap;
  ft = select(slide2, (cap / lanes::sqrt<kAvx>(ft2)) * ft, ft);
  const V3 f = fn + ft;
  const V3 roll = splat(-p.gamma) * (aw - bw);
  const V3 ti = cross(ai, f) + roll;
  const V3 tj = -cross(aj, f) - roll;
  const m64x4 sliding = slide1 | slide2;
  // The stores, transposed: per lane one 32-byte pair record {xi, overlap} and two gather entries
  // of 32 + 16 bytes ({f, t.x} and {t.y, t.z}).
  f64x4 rec[4], gi[4], gj[4];
  transpose({xi.x, xi.y, xi.z, overlap}, rec);
  transpose({f.x, f.y, f.z, ti.x}, gi);
  transpose({-f.x, -f.y, -f.z, tj.x}, gj);
  const f64x4 ti_lo = __builtin_shuffle(ti.y, ti.z, m64x4{0, 4, 1, 5});  // y0 z0 y1 z1
  const f64x4 ti_hi = __builtin_shuffle(ti.y, ti.z, m64x4{2, 6, 3, 7});  // y2 z2 y3 z3
  const f64x4 tj_lo = __builtin_shuffle(tj.y, tj.z, m64x4{0, 4, 1, 5});
  const f64x4 tj_hi = __builtin_shuffle(tj.y, tj.z, m64x4{2, 6, 3, 7});
  const int lanes_here = std::min(simd::kLanes, b.m - k);
  for (int l = 0; l < lanes_here; ++l) {
    if (special[l]) [[unlikely]] {
      scalar_lane(b, k + l, a, mi, p, h, d, dt);
      continue;
    }
    const std::int32_t q = b.q[k + l];
    if (!touching[l]) {
      open_pair(a, q);
      continue;
    }
    simd::store(&a.pdat[q].xi.x, rec[l]);
    a.pact[q] = sliding[l] ? kInContact | kSliding : kInContact;
    double* const ei = &a.gout[a.epos[q].i].f.x;
    double* const ej = &a.gout[a.epos[q].j].f.x;
    simd::store(ei, gi[l]);
    simd::store(ej, gj[l]);
    const f64x4& ti_yz = l < 2 ? ti_lo : ti_hi;
    const f64x4& tj_yz = l < 2 ? tj_lo : tj_hi;
    std::memcpy(ei + 4, reinterpret_cast<const double*>(&ti_yz) + 2 * (l & 1), 2 * sizeof(double));
    std::memcpy(ej + 4, reinterpret_cast<const double*>(&tj_yz) + 2 * (l & 1), 2 * sizeof(double));
    b.worst = std::max(b.worst, overlap[l]);
  }
}

/// The whole batch: padding, then the groups of four. Inlined into each instruction-set variant.
template <bool kAvx>
RODPILE_ALWAYS_INLINE void run_batch(PairBatch& b, const PairArrays& a, const MinImage& mi,
                                     const ContactParams& p, double h, double d, double dt) {
  // Pad the last group with copies of lane 0 (their results are computed but not stored).
  const int end = (b.m + simd::kLanes - 1) / simd::kLanes * simd::kLanes;
  for (int k = b.m; k < end; ++k) {
    b.q[k] = b.q[0];
    b.i[k] = b.i[0];
    b.j[k] = b.j[0];
  }
  if (h == 0.0) {
    for (int k = 0; k < end; k += simd::kLanes) four_lanes<true, kAvx>(b, k, a, mi, p, h, d, dt);
  } else {
    for (int k = 0; k < end; k += simd::kLanes) four_lanes<false, kAvx>(b, k, a, mi, p, h, d, dt);
  }
  b.m = 0;
}

#if defined(RODPILE_HAVE_AVX2_VARIANT)
// AVX2 without FMA: target("avx2") adds no FMA to the default build, and the whole project is
// compiled with -ffp-contract=off (CMakeLists.txt), so nothing is contracted even where the
// command line enables FMA (RODPILE_NATIVE): the bits stay the scalar code's.
__attribute__((target("avx2"))) void batch_avx2(PairBatch& b, const PairArrays& a, const MinImage& mi,
                                                const ContactParams& p, double h, double d, double dt) {
  run_batch<true>(b, a, mi, p, h, d, dt);
}
#endif

void batch_baseline(PairBatch& b, const PairArrays& a, const MinImage& mi, const ContactParams& p, double h,
                    double d, double dt) {
  run_batch<false>(b, a, mi, p, h, d, dt);
}

BatchIsa detect_isa() {
  const char* env = std::getenv("RODPILE_ISA");
  if (env != nullptr && std::string_view(env) == "baseline") return BatchIsa::kBaseline;
  return batch_isa_available(BatchIsa::kAvx2) ? BatchIsa::kAvx2 : BatchIsa::kBaseline;
}

}  // namespace

bool batch_isa_available(BatchIsa isa) {
  if (isa == BatchIsa::kBaseline) return true;
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  if (isa == BatchIsa::kAvx2) return __builtin_cpu_supports("avx2");
#endif
  return false;
}

BatchIsa batch_isa() {
  static const BatchIsa isa = detect_isa();
  return isa;
}

const char* batch_isa_name(BatchIsa isa) { return isa == BatchIsa::kAvx2 ? "avx2" : "baseline"; }

void eval_pair_batch(PairBatch& b, const PairArrays& a, const MinImage& mi, const ContactParams& p, double h,
                     double d, double dt, BatchIsa isa) {
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  if (isa == BatchIsa::kAvx2) {
    batch_avx2(b, a, mi, p, h, d, dt);
    return;
  }
#endif
  (void)isa;
  batch_baseline(b, a, mi, p, h, d, dt);
}

}  // namespace rodpile::pair
