#include "engine/pair_batch.hpp"

#include <cstdlib>
#include <string_view>

#include "core/simd.hpp"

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

using simd::f64x4;
using simd::m64x4;
using simd::select;
using simd::splat;
using simd::V3;
constexpr int kCap = PairBatch::kCap;

RODPILE_ALWAYS_INLINE V3 ld(const double (&a)[3][kCap], int k) {
  return {simd::load(a[0] + k), simd::load(a[1] + k), simd::load(a[2] + k)};
}
RODPILE_ALWAYS_INLINE void st(double (&a)[3][kCap], int k, const V3& v) {
  simd::store(a[0] + k, v.x);
  simd::store(a[1] + k, v.y);
  simd::store(a[2] + k, v.z);
}

/// detail::clamp_to, lane by lane: x < -h ? -h : (x > h ? h : x).
RODPILE_ALWAYS_INLINE f64x4 clamp_to(f64x4 x, f64x4 h, f64x4 minus_h) {
  return select(x < minus_h, minus_h, select(x > h, h, x));
}

/// Lanes k .. k+3. Each line is the scalar line of closest_points, eval_pair, contact_force or
/// project_history it copies, with its branches turned into selects (both sides computed, the
/// scalar code's side kept); NaN compares the same way in both.
template <bool kSphere>
RODPILE_ALWAYS_INLINE void lanes(PairBatch& b, int k, const ContactParams& p, double h, double d, double dt) {
  const f64x4 zero = splat(0.0);
  const V3 dcom = ld(b.dcom, k), ax = ld(b.ax, k), au = ld(b.au, k);
  const V3 cj = ax - dcom;
  V3 r;
  f64x4 s1;
  m64x4 special = zero < zero;  // all false
  if constexpr (kSphere) {
    r = -(cj - ax);
    s1 = zero;
  } else {
    // closest_points(ax, au, h, cj, bu, h)
    const V3 u2 = ld(b.bu, k);
    const V3 dd = cj - ax;
    const f64x4 c = dot(au, u2), e1 = dot(dd, au), e2 = dot(dd, u2);
    const f64x4 sigma = select(c >= zero, splat(1.0), splat(-1.0));
    const V3 n = cross(au, u2 - sigma * au);
    const f64x4 nn = norm2(n);
    // Near-parallel (and non-skew, nn <= 1e-300) lanes: the scalar blend.
    special = nn < splat(kParallelBlendSin * kParallelBlendSin);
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
  const m64x4 touching = ~(dist2 >= splat(d * d));  // as `if (dist2 >= d * d) return`: NaN touches
  const f64x4 dist = simd::sqrt(dist2);
  special |= touching & ~(dist > splat(kCrossingDist));  // crossing backbones: crossing_normal
  const V3 n = r / dist;
  const f64x4 overlap = splat(d) - dist;
  const V3 pi = ax + s1 * au;
  const V3 point = pi - (splat(0.5 * d) - splat(0.5) * overlap) * n;
  const V3 ai = point - ax;
  const V3 aj = point - cj;
  const V3 aw = ld(b.aw, k), bw = ld(b.bw, k);
  const V3 vrel = (ld(b.av, k) + cross(aw, ai)) - (ld(b.bv, k) + cross(bw, aj));
  // contact_force(p, n, overlap, vrel, xi, dt)
  const f64x4 vn = dot(vrel, n);
  const V3 vt = vrel - vn * n;
  f64x4 fn_mag = splat(p.kn) * overlap - splat(p.cn) * vn;
  if (p.clip_normal) fn_mag = select(fn_mag < zero, zero, fn_mag);
  const V3 fn = fn_mag * n;
  V3 xi = ld(b.xi, k);
  {  // project_history(xi, n)
    const f64x4 x2 = norm2(xi);
    const V3 pr = xi - dot(xi, n) * n;
    const f64x4 p2 = norm2(pr);
    const V3 z{zero, zero, zero};
    xi = select(x2 == zero, xi, select(p2 <= splat(1e-24) * x2, z, simd::sqrt(x2 / p2) * pr));
  }
  xi = xi + splat(dt) * vt;
  const f64x4 cap = splat(p.mu) * simd::fabs(fn_mag);
  const f64x4 spring2 = splat(p.kt * p.kt) * norm2(xi);
  const m64x4 slide1 = spring2 > cap * cap;
  xi = select(slide1, (cap / simd::sqrt(spring2)) * xi, xi);
  V3 ft = splat(-p.kt) * xi - splat(p.ct) * vt;
  const f64x4 ft2 = norm2(ft);
  const m64x4 slide2 = ft2 > cap * cap;
  ft = select(slide2, (cap / simd::sqrt(ft2)) * ft, ft);
  const V3 f = fn + ft;
  const V3 roll = splat(-p.gamma) * (aw - bw);
  st(b.xi, k, select(touching, xi, ld(b.xi, k)));
  st(b.f, k, f);
  st(b.ti, k, cross(ai, f) + roll);
  st(b.tj, k, -cross(aj, f) - roll);
  simd::store(b.overlap + k, overlap);
  simd::store(b.touching + k, touching);
  simd::store(b.special + k, special);
  simd::store(b.sliding + k, slide1 | slide2);
}

/// The whole batch: padding, then the groups of four. Inlined into each instruction-set variant.
RODPILE_ALWAYS_INLINE void run_batch(PairBatch& b, const ContactParams& p, double h, double d, double dt) {
  // Pad the last group with copies of lane 0 (finite values; their results are not read).
  const int end = (b.m + simd::kLanes - 1) / simd::kLanes * simd::kLanes;
  for (int k = b.m; k < end; ++k) {
    for (int c = 0; c < 3; ++c) {
      b.ax[c][k] = b.ax[c][0];
      b.au[c][k] = b.au[c][0];
      b.av[c][k] = b.av[c][0];
      b.aw[c][k] = b.aw[c][0];
      b.bu[c][k] = b.bu[c][0];
      b.bv[c][k] = b.bv[c][0];
      b.bw[c][k] = b.bw[c][0];
      b.dcom[c][k] = b.dcom[c][0];
      b.xi[c][k] = b.xi[c][0];
    }
  }
  if (h == 0.0) {
    for (int k = 0; k < end; k += simd::kLanes) lanes<true>(b, k, p, h, d, dt);
  } else {
    for (int k = 0; k < end; k += simd::kLanes) lanes<false>(b, k, p, h, d, dt);
  }
}

#if defined(__GNUC__) && defined(__x86_64__)
#define RODPILE_HAVE_AVX2_VARIANT 1
// AVX2 without FMA: target("avx2") adds no FMA to the default build, and the whole project is
// compiled with -ffp-contract=off (CMakeLists.txt), so nothing is contracted even where the
// command line enables FMA (RODPILE_NATIVE): the bits stay the scalar code's.
__attribute__((target("avx2"))) void batch_avx2(PairBatch& b, const ContactParams& p, double h, double d,
                                                double dt) {
  run_batch(b, p, h, d, dt);
}
#endif

void batch_baseline(PairBatch& b, const ContactParams& p, double h, double d, double dt) {
  run_batch(b, p, h, d, dt);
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

void eval_pair_batch(PairBatch& b, const ContactParams& p, double h, double d, double dt, BatchIsa isa) {
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  if (isa == BatchIsa::kAvx2) {
    batch_avx2(b, p, h, d, dt);
    return;
  }
#endif
  (void)isa;
  batch_baseline(b, p, h, d, dt);
}

}  // namespace rodpile::pair
