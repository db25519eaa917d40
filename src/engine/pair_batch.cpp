#include "engine/pair_batch.hpp"

#if defined(__GNUC__) && defined(__x86_64__)
#include <immintrin.h>
#endif

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <string_view>

#include "core/simd.hpp"
#include "engine/lanes.hpp"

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
using simd::f64x8;
using simd::m64x4;
using simd::select;
using simd::splat;
using simd::V3;
using simd::V3T;

/// The records of a group's rods, as lanes: three aligned row loads per rod and three 4 x 4
/// transposes per four rods. The tag Width<F> picks the width.
template <class F>
struct Width {};
template <class F>
struct Recs {
  V3T<F> x, u, v, w;
};
RODPILE_ALWAYS_INLINE Recs<f64x4> load_recs(const RodKin* kin, const std::int32_t* idx,
                                            Width<f64x4> /*width*/) {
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
RODPILE_ALWAYS_INLINE V3T<f64x8> cat(const V3& a, const V3& b) {
  return {{a.x, b.x}, {a.y, b.y}, {a.z, b.z}};
}
RODPILE_ALWAYS_INLINE Recs<f64x8> load_recs(const RodKin* kin, const std::int32_t* idx,
                                            Width<f64x8> /*width*/) {
  const Recs<f64x4> a = load_recs(kin, idx, Width<f64x4>{}), b = load_recs(kin, idx + 4, Width<f64x4>{});
  return {cat(a.x, b.x), cat(a.u, b.u), cat(a.v, b.v), cat(a.w, b.w)};
}

using lanes::quarter;

/// detail::clamp_to, lane by lane: x < -h ? -h : (x > h ? h : x).
template <class F>
RODPILE_ALWAYS_INLINE F clamp_to(F x, F h, F minus_h) {
  return select(x < minus_h, minus_h, select(x > h, h, x));
}

/// The instruction-set variants of the kernel.
enum class Level { kBaseline, kAvx2, kAvx512 };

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
  a.pact[q] = state_bits(e.cf);
  if (e.cf.slip > 0.0) a.pslip[q] += e.cf.slip;
  a.gout[a.epos[q].i] = {e.f, e.ti};
  a.gout[a.epos[q].j] = {-e.f, e.tj};
  b.worst = std::max(b.worst, e.overlap);
}

/// contact_law's operations on W lanes (physics/contact_law.hpp, ScalarNum for the scalar's).
template <class F, bool kAvx>
struct LaneNum {
  static RODPILE_ALWAYS_INLINE F S(double x) { return splat<F>(x); }
  static RODPILE_ALWAYS_INLINE F sqrt(F x) { return lanes::sqrt<kAvx>(x); }
  static RODPILE_ALWAYS_INLINE F fabs(F x) { return simd::fabs(x); }
  template <class M>
  static RODPILE_ALWAYS_INLINE F sel(M m, F a, F b) {
    return select(m, a, b);
  }
  template <class M>
  static RODPILE_ALWAYS_INLINE V3T<F> sel(M m, const V3T<F>& a, const V3T<F>& b) {
    return select(m, a, b);
  }
};

/// Lanes k .. k+W-1 of a group of W = 4 or 8 (those below b.m are stored). Each line is the
/// scalar line of MinImage, out_of_reach, closest_points, eval_pair, contact_force or
/// project_history it copies, with its branches turned into selects (both sides computed, the
/// scalar code's side kept); NaN compares the same way in both.
template <class F, bool kSphere, bool kAvx>
RODPILE_ALWAYS_INLINE void group(PairBatch& b, int k, const PairArrays& a, const MinImage& mi,
                                 const ContactParams& p, double h, double d, double dt) {
  using M = simd::mask_of<F>;
  using V = V3T<F>;
  constexpr int kW = simd::kWidth<F>;
  const auto S = [](double x) { return splat<F>(x); };
  const F zero = S(0.0);
  const Recs<F> ri = load_recs(a.kin, b.i + k, Width<F>{}), rj = load_recs(a.kin, b.j + k, Width<F>{});
  const V ax = ri.x, au = ri.u;
  const V dcom = min_image(mi, ax - rj.x);
  const double reach = 2.0 * h + d;
  const M far = norm2(dcom) >= S(reach * reach);  // out_of_reach
  const V cj = ax - dcom;
  V r;
  F s1;
  M special = zero < zero;  // all false
  if constexpr (kSphere) {
    r = -(cj - ax);
    s1 = zero;
  } else {
    // closest_points(ax, au, h, cj, bu, h)
    const V u2 = rj.u;
    const V dd = cj - ax;
    const F c = dot(au, u2), e1 = dot(dd, au), e2 = dot(dd, u2);
    const F sigma = select(c >= zero, S(1.0), S(-1.0));
    const V n = cross(au, u2 - sigma * au);
    const F nn = norm2(n);
    // Near-parallel (and non-skew, nn <= 1e-300) lanes within reach: the scalar blend.
    special = ~far & (nn < S(kParallelBlendSin * kParallelBlendSin));
    const F hv = S(h), mh = S(-h);
    F s = clamp_to(dot(cross(dd, u2), n) / nn, hv, mh);
    F t = c * s - e2;
    const M above = t > hv, below = t < mh;
    s = select(above, clamp_to(e1 + c * hv, hv, mh), select(below, clamp_to(e1 - c * hv, hv, mh), s));
    t = select(above, hv, select(below, mh, t));
    s1 = s;
    r = s * au - t * u2 - dd;
  }
  const F dist2 = norm2(r);
  const M touching = ~far & ~(dist2 >= S(d * d));  // as `if (dist2 >= d * d) return`: NaN touches
  const F dist = lanes::sqrt<kAvx>(dist2);
  special |= touching & ~(dist > S(kCrossingDist));  // crossing backbones: crossing_normal
  const V n = r / dist;
  const F overlap = S(d) - dist;
  const V pi = ax + s1 * au;
  const V point = pi - (S(0.5 * d) - S(0.5) * overlap) * n;
  const V ai = point - ax;
  const V aj = point - cj;
  const V aw = ri.w, bw = rj.w;
  const V vrel = (ri.v + cross(aw, ai)) - (rj.v + cross(bw, aj));
  V xi;
  {  // the springs: row loads of the pair records, transposed (the fourth column is the overlap)
    f64x4 cols[2][4];
    for (int g = 0; g < kW / 4; ++g) {
      f64x4 rows[4];
      for (int l = 0; l < 4; ++l) rows[l] = simd::load(&a.pdat[b.q[k + 4 * g + l]].xi.x);
      transpose(rows, cols[g]);
    }
    if constexpr (kW == 4)
      xi = {cols[0][0], cols[0][1], cols[0][2]};
    else
      xi = cat(V3{cols[0][0], cols[0][1], cols[0][2]}, V3{cols[1][0], cols[1][1], cols[1][2]});
  }
  // eqs. (1)-(2): physics/contact_law.hpp's contact_law, the scalar reference's own code
  const auto law = contact_law<LaneNum<F, kAvx>>(p, n, overlap, vrel, xi, dt);
  xi = law.xi;
  const V fn = law.fn, ft = law.ft;
  const M sliding = law.sliding, spring_cap = law.spring_cap, opening = law.opening;
  const F slip = law.slip;
  const V f = fn + ft;
  const V roll = S(-p.gamma) * (aw - bw);
  const V ti = cross(ai, f) + roll;
  const V tj = -cross(aj, f) - roll;
  const int lanes_here = std::min(kW, b.m - k);
  // The stores, four lanes at a time and transposed: per lane one 32-byte pair record
  // {xi, overlap} and two gather entries of 32 + 16 bytes ({f, t.x} and {t.y, t.z}).
  for (int g = 0; g < kW / 4; ++g) {
    const auto Q = [g](F x) { return quarter(x, g); };
    f64x4 rec[4], gi[4], gj[4];
    transpose({Q(xi.x), Q(xi.y), Q(xi.z), Q(overlap)}, rec);
    transpose({Q(f.x), Q(f.y), Q(f.z), Q(ti.x)}, gi);
    transpose({-Q(f.x), -Q(f.y), -Q(f.z), Q(tj.x)}, gj);
    const f64x4 tiy = Q(ti.y), tiz = Q(ti.z), tjy = Q(tj.y), tjz = Q(tj.z);
    const f64x4 ti_lo = __builtin_shuffle(tiy, tiz, m64x4{0, 4, 1, 5});  // y0 z0 y1 z1
    const f64x4 ti_hi = __builtin_shuffle(tiy, tiz, m64x4{2, 6, 3, 7});  // y2 z2 y3 z3
    const f64x4 tj_lo = __builtin_shuffle(tjy, tjz, m64x4{0, 4, 1, 5});
    const f64x4 tj_hi = __builtin_shuffle(tjy, tjz, m64x4{2, 6, 3, 7});
    const f64x4 ov = Q(overlap);
    const m64x4 special_g = quarter(special, g), touching_g = quarter(touching, g);
    const m64x4 flags_g = (quarter(sliding, g) & kSliding) | (quarter(spring_cap, g) & kSpringCap) |
                          (quarter(opening, g) & kOpening);
    const f64x4 slip_g = Q(slip);
    for (int l = 0; l < std::min(4, lanes_here - 4 * g); ++l) {
      const int lane = 4 * g + l;
      if (special_g[l]) [[unlikely]] {
        scalar_lane(b, k + lane, a, mi, p, h, d, dt);
        continue;
      }
      const std::int32_t q = b.q[k + lane];
      if (!touching_g[l]) {
        open_pair(a, q);
        continue;
      }
      simd::store(&a.pdat[q].xi.x, rec[l]);
      a.pact[q] = static_cast<std::uint8_t>(kInContact | flags_g[l]);
      if (slip_g[l] > 0.0) a.pslip[q] += slip_g[l];
      double* const ei = &a.gout[a.epos[q].i].f.x;
      double* const ej = &a.gout[a.epos[q].j].f.x;
      simd::store(ei, gi[l]);
      simd::store(ej, gj[l]);
      const f64x4& ti_yz = l < 2 ? ti_lo : ti_hi;
      const f64x4& tj_yz = l < 2 ? tj_lo : tj_hi;
      std::memcpy(ei + 4, reinterpret_cast<const double*>(&ti_yz) + 2 * (l & 1), 2 * sizeof(double));
      std::memcpy(ej + 4, reinterpret_cast<const double*>(&tj_yz) + 2 * (l & 1), 2 * sizeof(double));
      b.worst = std::max(b.worst, ov[l]);
    }
  }
}

/// The whole batch: padding, then the groups. Inlined into each instruction-set variant.
/// Rods on AVX2 go eight lanes at a time (two independent four-lane chains side by side:
/// 1.05x on the bench states, 1.1x in BM_PairBatch, the same bits). Spheres, whose law is the
/// short part, and the baseline build, which has only 16 128-bit registers, stay at four. The
/// AVX-512 variant is the same code in EVEX encoding (32 vector registers and mask registers:
/// fewer spills), with spheres at eight lanes too; one 512-bit register per eight lanes ran
/// slower ("Tried and reverted" in log/performance-rounds.md).
template <Level kLevel>
RODPILE_ALWAYS_INLINE void run_batch(PairBatch& b, const PairArrays& a, const MinImage& mi,
                                     const ContactParams& p, double h, double d, double dt) {
  constexpr bool kAvx = kLevel != Level::kBaseline;
  // Pad the last group with copies of lane 0 (their results are computed but not stored).
  static_assert(PairBatch::kCap % 8 == 0);
  const int end = (b.m + 7) / 8 * 8;
  for (int k = b.m; k < end; ++k) {
    b.q[k] = b.q[0];
    b.i[k] = b.i[0];
    b.j[k] = b.j[0];
  }
  if (h == 0.0) {
    if constexpr (kLevel == Level::kAvx512)
      for (int k = 0; k < b.m; k += 8) group<f64x8, true, true>(b, k, a, mi, p, h, d, dt);
    else
      for (int k = 0; k < b.m; k += 4) group<f64x4, true, kAvx>(b, k, a, mi, p, h, d, dt);
  } else if constexpr (kAvx) {
    for (int k = 0; k < b.m; k += 8) group<f64x8, false, kAvx>(b, k, a, mi, p, h, d, dt);
  } else {
    for (int k = 0; k < b.m; k += 4) group<f64x4, false, kAvx>(b, k, a, mi, p, h, d, dt);
  }
  b.m = 0;
}

#if defined(RODPILE_HAVE_AVX2_VARIANT)
// AVX2 without FMA: target("avx2") adds no FMA to the default build, and the whole project is
// compiled with -ffp-contract=off (CMakeLists.txt), so nothing is contracted even where the
// command line enables FMA (RODPILE_NATIVE): the bits stay the scalar code's.
__attribute__((target("avx2"))) void batch_avx2(PairBatch& b, const PairArrays& a, const MinImage& mi,
                                                const ContactParams& p, double h, double d, double dt) {
  run_batch<Level::kAvx2>(b, a, mi, p, h, d, dt);
}
// The same code for AVX-512 (F, DQ, VL and BW, as batch_isa_available checks): 256-bit vectors in EVEX
// encoding, 32 registers and mask registers for the selects; again nothing contracted.
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) void batch_avx512(
    PairBatch& b, const PairArrays& a, const MinImage& mi, const ContactParams& p, double h, double d,
    double dt) {
  run_batch<Level::kAvx512>(b, a, mi, p, h, d, dt);
}
#endif

void batch_baseline(PairBatch& b, const PairArrays& a, const MinImage& mi, const ContactParams& p, double h,
                    double d, double dt) {
  run_batch<Level::kBaseline>(b, a, mi, p, h, d, dt);
}

/// skip_filter, one pair at a time: a compaction without a branch on the outcome (about half
/// of the pairs are skipped, in no predictable order); only opening a contact branches.
RODPILE_ALWAYS_INLINE int filter_scalar(const PairArrays& a, const PairIdx* pij, const double* gap0,
                                        const double* disp, double margin, std::int32_t q0, std::int32_t q1,
                                        const Candidates& cand) {
  int nc = 0;
  for (std::int32_t q = q0; q < q1; ++q) {
    const PairIdx p = pij[q];
    const bool skip = gap0[q] > disp[p.i] + disp[p.j] + margin;
    cand.q[nc] = q;
    cand.i[nc] = p.i;
    cand.j[nc] = p.j;
    nc += !skip;
    if (skip & (a.pact[q] != 0)) open_pair(a, q);
  }
  return nc;
}

#if defined(RODPILE_HAVE_AVX2_VARIANT)
/// skip_filter, eight pairs per step. The indices of a group's survivors are compressed in a
/// register and stored as a whole group of eight (a compressing store to memory is slow on some
/// AMD cores); the entries past the survivors are overwritten by the next group.
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) int filter_avx512(
    const PairArrays& a, const PairIdx* pij, const double* gap0, const double* disp, double margin,
    std::int32_t q0, std::int32_t q1, const Candidates& cand) {
  static_assert(sizeof(PairIdx) == 8 && offsetof(PairIdx, j) == 4);
  const __m512d mg = _mm512_set1_pd(margin);
  const __m256i iota = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  int nc = 0;
  std::int32_t q = q0;
  for (; q + 8 <= q1; q += 8) {
    const __m512i pr = _mm512_loadu_si512(pij + q);  // i0 j0 i1 j1 ... (int32)
    // (the zero-masked forms: the plain ones start from an undefined register, which GCC 12
    // reports as maybe uninitialized)
    const __m256i ii = _mm512_maskz_cvtepi64_epi32(0xff, pr);  // the low half of each pair: i
    const __m256i jj = _mm512_maskz_cvtepi64_epi32(0xff, _mm512_maskz_srli_epi64(0xff, pr, 32));
    const __m512d di = _mm512_mask_i32gather_pd(_mm512_setzero_pd(), 0xff, ii, disp, 8);
    const __m512d dj = _mm512_mask_i32gather_pd(_mm512_setzero_pd(), 0xff, jj, disp, 8);
    // gap0 > (di + dj) + margin, ordered and quiet: false for NaN, as the scalar comparison
    const __mmask8 skip =
        _mm512_cmp_pd_mask(_mm512_loadu_pd(gap0 + q), _mm512_add_pd(_mm512_add_pd(di, dj), mg), _CMP_GT_OQ);
    const __mmask8 keep = static_cast<__mmask8>(~skip);
    const __m256i idx = _mm256_add_epi32(_mm256_set1_epi32(q), iota);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(cand.q + nc), _mm256_maskz_compress_epi32(keep, idx));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(cand.i + nc), _mm256_maskz_compress_epi32(keep, ii));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(cand.j + nc), _mm256_maskz_compress_epi32(keep, jj));
    nc += __builtin_popcount(keep);
    const __m128i act = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(a.pact + q));
    const unsigned open = skip & static_cast<unsigned>(_mm_test_epi8_mask(act, act));
    if (open != 0) [[unlikely]]
      for (int l = 0; l < 8; ++l)
        if ((open >> l) & 1) open_pair(a, q + l);
  }
  return nc + filter_scalar(a, pij, gap0, disp, margin, q, q1, cand.from(nc));
}

/// For each 4-bit mask, the byte shuffle that packs the 32-bit lanes whose bit is set to the
/// front (the rest of the vector: don't care).
struct CompressLut {
  alignas(16) std::uint8_t b[16][16];
  constexpr CompressLut() : b{} {
    for (int m = 0; m < 16; ++m) {
      int k = 0;
      for (int l = 0; l < 4; ++l)
        if ((m >> l) & 1) {
          for (int byte = 0; byte < 4; ++byte) b[m][4 * k + byte] = static_cast<std::uint8_t>(4 * l + byte);
          ++k;
        }
      for (; k < 4; ++k)
        for (int byte = 0; byte < 4; ++byte) b[m][4 * k + byte] = 0x80;  // zero
    }
  }
};
constexpr CompressLut kCompress4;

/// skip_filter, four pairs per step on AVX2: gathers as on AVX-512, the survivors' indices
/// packed with a byte shuffle from a table (AVX2 has no compress).
__attribute__((target("avx2"))) int filter_avx2(const PairArrays& a, const PairIdx* pij, const double* gap0,
                                                const double* disp, double margin, std::int32_t q0,
                                                std::int32_t q1, const Candidates& cand) {
  const __m256d mg = _mm256_set1_pd(margin);
  const __m256i split = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);  // i0 i1 i2 i3 | j0 j1 j2 j3
  const __m128i iota = _mm_setr_epi32(0, 1, 2, 3);
  const __m256d all = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
  int nc = 0;
  std::int32_t q = q0;
  for (; q + 4 <= q1; q += 4) {
    const __m256i pr =
        _mm256_permutevar8x32_epi32(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(pij + q)), split);
    // (the masked form from zero: the plain one starts from an undefined register, which GCC 12
    // reports as maybe uninitialized)
    const __m256d di =
        _mm256_mask_i32gather_pd(_mm256_setzero_pd(), disp, _mm256_castsi256_si128(pr), all, 8);
    const __m256d dj =
        _mm256_mask_i32gather_pd(_mm256_setzero_pd(), disp, _mm256_extracti128_si256(pr, 1), all, 8);
    const __m256d sk =
        _mm256_cmp_pd(_mm256_loadu_pd(gap0 + q), _mm256_add_pd(_mm256_add_pd(di, dj), mg), _CMP_GT_OQ);
    const unsigned skip = static_cast<unsigned>(_mm256_movemask_pd(sk));
    const unsigned keep = ~skip & 0xfu;
    const __m128i idx = _mm_add_epi32(_mm_set1_epi32(q), iota);
    const __m128i lut = _mm_load_si128(reinterpret_cast<const __m128i*>(kCompress4.b[keep]));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(cand.q + nc), _mm_shuffle_epi8(idx, lut));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(cand.i + nc),
                     _mm_shuffle_epi8(_mm256_castsi256_si128(pr), lut));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(cand.j + nc),
                     _mm_shuffle_epi8(_mm256_extracti128_si256(pr, 1), lut));
    nc += __builtin_popcount(keep);
    std::uint32_t act4;
    std::memcpy(&act4, a.pact + q, sizeof act4);
    const __m128i zero = _mm_cmpeq_epi8(_mm_cvtsi32_si128(static_cast<int>(act4)), _mm_setzero_si128());
    const unsigned open = skip & ~static_cast<unsigned>(_mm_movemask_epi8(zero));
    if (open != 0) [[unlikely]]
      for (int l = 0; l < 4; ++l)
        if ((open >> l) & 1) open_pair(a, q + l);
  }
  return nc + filter_scalar(a, pij, gap0, disp, margin, q, q1, cand.from(nc));
}
#endif

/// stage_in_reach, one candidate at a time: a compaction without a branch on the outcome (about
/// half of the spheres' candidates are out of reach, in no predictable order).
constexpr int kReachAhead = 16;  // candidates between a partner record's prefetch and its use
/// What the kernel rewrites for candidate pair q, asked for (for writing) at the reach test: its
/// gather entries, and its pair record. For spheres a block's staged pairs are a sparse few of
/// its records, which the hardware's stream prefetch misses (the record's prefetch: medians
/// 1.02-1.03x over 40 interleaved rounds; in the rods' loop, whose contacts are dense, it gained
/// nothing, 0.95x over 6, so the rods' loop asks for the entries only).
RODPILE_ALWAYS_INLINE void prefetch_candidate(const PairArrays& a, std::int32_t q) {
  prefetch_entries(a.gout, a.epos, q);
  __builtin_prefetch(&a.pdat[q], 1);
}
/// (Candidates c .. nc while b.m <= limit, limit < kCap.)
RODPILE_ALWAYS_INLINE int reach_scalar(PairBatch& b, const PairArrays& a, const Candidates& cand, int c,
                                       int nc, const MinImage& mi, double h, double d, int limit) {
  for (; c < nc && b.m <= limit; ++c) {
    const std::int32_t q = cand.q[c];
    const PairIdx p{cand.i[c], cand.j[c]};
    // The partner's record, which the reach test reads first (its load was a fifth of a sphere
    // step): ask for it kReachAhead candidates early.
    if (c + kReachAhead < nc) __builtin_prefetch(&a.kin[cand.j[c + kReachAhead]]);
    const bool far = out_of_reach(mi(a.kin[p.i].x - a.kin[p.j].x), h, d);
    b.stage(q, p.i, p.j);
    prefetch_candidate(a, q);
    b.m += !far;
    if (far & (a.pact[q] != 0)) open_pair(a, q);
  }
  return c;
}

/// Candidates c .. c+w-1 of a vector group: which are marked in contact (bit l for c + l), and
/// the prefetches of reach_scalar for them; shared by both vector variants.
RODPILE_ALWAYS_INLINE unsigned in_contact_lanes(const PairArrays& a, const Candidates& cand, int c, int w) {
  unsigned act = 0;
  for (int l = 0; l < w; ++l) act |= static_cast<unsigned>(a.pact[cand.q[c + l]] != 0) << l;
  return act;
}
RODPILE_ALWAYS_INLINE void prefetch_group(const PairArrays& a, const Candidates& cand, int c, int nc, int w) {
  for (int l = 0; l < w; ++l) {
    if (c + l + kReachAhead < nc) __builtin_prefetch(&a.kin[cand.j[c + l + kReachAhead]]);
    prefetch_candidate(a, cand.q[c + l]);
  }
}

#if defined(RODPILE_HAVE_AVX2_VARIANT)
/// The minimum image of one axis, d - len * nearest_int(d * inv) as MinImage (and
/// lanes::min_image, which the AVX2 variant uses), eight lanes in one register; false when some
/// lane needs std::nearbyint (|d * inv| >= 2^51 or NaN): the caller then takes the scalar path
/// for the group.
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) inline bool min_image8(__m512d& dx, double len,
                                                                                     double inv) {
  const __m512d t = _mm512_mul_pd(dx, _mm512_set1_pd(inv));
  const __m512d sign = _mm512_set1_pd(-0.0);
  const __m512d mag = _mm512_andnot_pd(sign, t);
  if (_mm512_cmp_pd_mask(mag, _mm512_set1_pd(2251799813685248.0), _CMP_LT_OQ) != 0xff) return false;
  const __m512d magic = _mm512_set1_pd(6755399441055744.0);
  const __m512d r = _mm512_sub_pd(_mm512_add_pd(t, magic), magic);
  const __m512d n = _mm512_or_pd(_mm512_andnot_pd(sign, r), _mm512_and_pd(sign, t));  // copysign(r, t)
  dx = _mm512_sub_pd(dx, _mm512_mul_pd(_mm512_set1_pd(len), n));
  return true;
}

/// stage_in_reach, eight candidates per step.
__attribute__((target("avx512f,avx512dq,avx512vl,avx512bw"))) int reach_avx512(PairBatch& b,
                                                                               const PairArrays& a,
                                                                               const Candidates& cand, int c,
                                                                               int nc, const MinImage& mi,
                                                                               double h, double d) {
  static_assert(sizeof(RodKin) == 12 * sizeof(double) && offsetof(RodKin, x) == 0);
  const double reach = 2.0 * h + d;
  const __m512d reach2 = _mm512_set1_pd(reach * reach);
  const double* const kx = &a.kin[0].x.x;
  const __m256i twelve = _mm256_set1_epi32(12);
  const __m512d zero = _mm512_setzero_pd();
  constexpr int kLimit = PairBatch::kCap - kReachGroup;
  while (c + 8 <= nc && b.m <= kLimit) {
    prefetch_group(a, cand, c, nc, 8);
    const __m256i cq = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cand.q + c));
    const __m256i ii = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cand.i + c));
    const __m256i jj = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(cand.j + c));
    const __m256i ri = _mm256_mullo_epi32(ii, twelve), rj = _mm256_mullo_epi32(jj, twelve);
    __m512d dc[3];
    for (int k = 0; k < 3; ++k)
      dc[k] = _mm512_sub_pd(_mm512_mask_i32gather_pd(zero, 0xff, ri, kx + k, 8),
                            _mm512_mask_i32gather_pd(zero, 0xff, rj, kx + k, 8));
    bool ok = true;
    for (int k = 0; k < 3; ++k)
      if (mi.p[k]) ok = ok && min_image8(dc[k], mi.len[k], mi.inv[k]);
    if (!ok) [[unlikely]] {  // the group one by one (b has room for all eight)
      c = reach_scalar(b, a, cand, c, c + 8, mi, h, d, PairBatch::kCap - 1);
      continue;
    }
    const __m512d n2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(dc[0], dc[0]), _mm512_mul_pd(dc[1], dc[1])),
                                     _mm512_mul_pd(dc[2], dc[2]));
    const __mmask8 far = _mm512_cmp_pd_mask(n2, reach2, _CMP_GE_OQ);  // NaN: not far, as the scalar test
    const __mmask8 keep = static_cast<__mmask8>(~far);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(b.q + b.m), _mm256_maskz_compress_epi32(keep, cq));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(b.i + b.m), _mm256_maskz_compress_epi32(keep, ii));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(b.j + b.m), _mm256_maskz_compress_epi32(keep, jj));
    b.m += __builtin_popcount(keep);
    const unsigned open = far & in_contact_lanes(a, cand, c, 8);
    if (open != 0) [[unlikely]]
      for (int l = 0; l < 8; ++l)
        if ((open >> l) & 1) open_pair(a, cand.q[c + l]);
    c += 8;
  }
  return reach_scalar(b, a, cand, c, nc, mi, h, d, kLimit);
}

/// stage_in_reach, four candidates per step; the staged lanes packed with kCompress4.
__attribute__((target("avx2"))) int reach_avx2(PairBatch& b, const PairArrays& a, const Candidates& cand,
                                               int c, int nc, const MinImage& mi, double h, double d) {
  const double reach = 2.0 * h + d;
  const __m256d reach2 = _mm256_set1_pd(reach * reach);
  const double* const kx = &a.kin[0].x.x;
  const __m128i twelve = _mm_set1_epi32(12);
  const __m256d zero = _mm256_setzero_pd();
  const __m256d all = _mm256_castsi256_pd(_mm256_set1_epi64x(-1));
  constexpr int kLimit = PairBatch::kCap - kReachGroup;
  while (c + 4 <= nc && b.m <= kLimit) {
    prefetch_group(a, cand, c, nc, 4);
    const __m128i cq = _mm_loadu_si128(reinterpret_cast<const __m128i*>(cand.q + c));
    const __m128i ii = _mm_loadu_si128(reinterpret_cast<const __m128i*>(cand.i + c));
    const __m128i jj = _mm_loadu_si128(reinterpret_cast<const __m128i*>(cand.j + c));
    const __m128i ri = _mm_mullo_epi32(ii, twelve), rj = _mm_mullo_epi32(jj, twelve);
    __m256d dc[3];
    for (int k = 0; k < 3; ++k)
      dc[k] = _mm256_sub_pd(_mm256_mask_i32gather_pd(zero, kx + k, ri, all, 8),
                            _mm256_mask_i32gather_pd(zero, kx + k, rj, all, 8));
    // (MinImage lane by lane, std::nearbyint for lanes beyond 2^51 or NaN, as in the kernel)
    const simd::f64x4 n2 = simd::norm2(lanes::min_image(mi, V3{dc[0], dc[1], dc[2]}));
    const unsigned far =
        static_cast<unsigned>(_mm256_movemask_pd(_mm256_cmp_pd(n2, reach2, _CMP_GE_OQ)));  // NaN: not far
    const unsigned keep = ~far & 0xfu;
    const __m128i lut = _mm_load_si128(reinterpret_cast<const __m128i*>(kCompress4.b[keep]));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(b.q + b.m), _mm_shuffle_epi8(cq, lut));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(b.i + b.m), _mm_shuffle_epi8(ii, lut));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(b.j + b.m), _mm_shuffle_epi8(jj, lut));
    b.m += __builtin_popcount(keep);
    const unsigned open = far & in_contact_lanes(a, cand, c, 4);
    if (open != 0) [[unlikely]]
      for (int l = 0; l < 4; ++l)
        if ((open >> l) & 1) open_pair(a, cand.q[c + l]);
    c += 4;
  }
  return reach_scalar(b, a, cand, c, nc, mi, h, d, kLimit);
}
#endif

BatchIsa detect_isa() {
  const char* env = std::getenv("RODPILE_ISA");
  const std::string_view want = env != nullptr ? env : "";
  if (want == "baseline") return BatchIsa::kBaseline;
  if (want != "avx2" && batch_isa_available(BatchIsa::kAvx512)) return BatchIsa::kAvx512;
  return batch_isa_available(BatchIsa::kAvx2) ? BatchIsa::kAvx2 : BatchIsa::kBaseline;
}

}  // namespace

bool batch_isa_available(BatchIsa isa) {
  if (isa == BatchIsa::kBaseline) return true;
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  if (isa == BatchIsa::kAvx2) return __builtin_cpu_supports("avx2");
  if (isa == BatchIsa::kAvx512)  // all four: the filters below use byte masks (BW)
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
#endif
  return false;
}

BatchIsa batch_isa() {
  static const BatchIsa isa = detect_isa();
  return isa;
}

const char* batch_isa_name(BatchIsa isa) {
  switch (isa) {
    case BatchIsa::kAvx512:
      return "avx512";
    case BatchIsa::kAvx2:
      return "avx2";
    default:
      return "baseline";
  }
}

int skip_filter(const PairArrays& a, const PairIdx* pij, const double* gap0, const double* disp,
                double margin, std::int32_t q0, std::int32_t q1, const Candidates& cand, BatchIsa isa) {
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  if (isa == BatchIsa::kAvx512) return filter_avx512(a, pij, gap0, disp, margin, q0, q1, cand);
  if (isa == BatchIsa::kAvx2) return filter_avx2(a, pij, gap0, disp, margin, q0, q1, cand);
#endif
  (void)isa;
  return filter_scalar(a, pij, gap0, disp, margin, q0, q1, cand);
}

int stage_in_reach(PairBatch& b, const PairArrays& a, const Candidates& cand, int c, int nc,
                   const MinImage& mi, double h, double d, BatchIsa isa) {
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  if (isa == BatchIsa::kAvx512) return reach_avx512(b, a, cand, c, nc, mi, h, d);
  if (isa == BatchIsa::kAvx2) return reach_avx2(b, a, cand, c, nc, mi, h, d);
#endif
  (void)isa;
  return reach_scalar(b, a, cand, c, nc, mi, h, d, PairBatch::kCap - kReachGroup);
}

void eval_pair_batch(PairBatch& b, const PairArrays& a, const MinImage& mi, const ContactParams& p, double h,
                     double d, double dt, BatchIsa isa) {
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  if (isa == BatchIsa::kAvx512) {
    batch_avx512(b, a, mi, p, h, d, dt);
    return;
  }
  if (isa == BatchIsa::kAvx2) {
    batch_avx2(b, a, mi, p, h, d, dt);
    return;
  }
#endif
  (void)isa;
  batch_baseline(b, a, mi, p, h, d, dt);
}

}  // namespace rodpile::pair
