#pragma once
// Lane helpers shared by the engine's vector kernels (engine/pair_batch.cpp,
// engine/rod_pass.cpp): 4 x 4 transposes for loading and storing records, the lane-wise
// nearest_int and minimum image (four lanes, or eight as two halves), and the square root that
// the AVX2 variants issue as one instruction. Each gives the bits of the scalar code it mirrors.
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "core/simd.hpp"
#include "engine/pair_eval.hpp"

/// The kernels have an AVX2 variant (a function with target("avx2"), chosen at run time).
#if defined(__GNUC__) && defined(__x86_64__)
#define RODPILE_HAVE_AVX2_VARIANT 1
#endif

namespace rodpile::lanes {

using simd::f64x4;
using simd::m64x4;
using simd::splat;
using simd::V3;

/// Row r of a 4 x 4 block of doubles becomes column r: c[k][l] = r[l][k]. Unpacks within the
/// 128-bit halves, then swaps halves (unpcklpd/unpckhpd and vperm2f128 on AVX2).
RODPILE_ALWAYS_INLINE void transpose(const f64x4 (&r)[4], f64x4 (&c)[4]) {
  const f64x4 t0 = __builtin_shuffle(r[0], r[1], m64x4{0, 4, 2, 6});
  const f64x4 t1 = __builtin_shuffle(r[0], r[1], m64x4{1, 5, 3, 7});
  const f64x4 t2 = __builtin_shuffle(r[2], r[3], m64x4{0, 4, 2, 6});
  const f64x4 t3 = __builtin_shuffle(r[2], r[3], m64x4{1, 5, 3, 7});
  c[0] = __builtin_shuffle(t0, t2, m64x4{0, 1, 4, 5});
  c[1] = __builtin_shuffle(t1, t3, m64x4{0, 1, 4, 5});
  c[2] = __builtin_shuffle(t0, t2, m64x4{2, 3, 6, 7});
  c[3] = __builtin_shuffle(t1, t3, m64x4{2, 3, 6, 7});
}

/// Four consecutive Vec3 (12 doubles, AoS) as lanes: three unaligned loads and shuffles.
RODPILE_ALWAYS_INLINE V3 load_vec3s(const Vec3* p) {
  const double* d = &p->x;
  const f64x4 r0 = simd::load(d), r1 = simd::load(d + 4), r2 = simd::load(d + 8);
  // r0 = x0 y0 z0 x1, r1 = y1 z1 x2 y2, r2 = z2 x3 y3 z3
  const f64x4 x = __builtin_shuffle(__builtin_shuffle(r0, r1, m64x4{0, 3, 6, 0}), r2, m64x4{0, 1, 2, 5});
  const f64x4 y = __builtin_shuffle(__builtin_shuffle(r0, r1, m64x4{1, 4, 7, 0}), r2, m64x4{0, 1, 2, 6});
  const f64x4 z = __builtin_shuffle(__builtin_shuffle(r0, r1, m64x4{2, 5, 0, 0}), r2, m64x4{0, 1, 4, 7});
  return {x, y, z};
}

/// The inverse of load_vec3s: four lanes back into four consecutive Vec3.
RODPILE_ALWAYS_INLINE void store_vec3s(Vec3* p, const V3& v) {
  double* d = &p->x;
  const f64x4 r0 = __builtin_shuffle(__builtin_shuffle(v.x, v.y, m64x4{0, 4, 0, 1}), v.z, m64x4{0, 1, 4, 3});
  const f64x4 r1 = __builtin_shuffle(__builtin_shuffle(v.y, v.x, m64x4{1, 1, 6, 2}), v.z, m64x4{0, 5, 2, 3});
  const f64x4 r2 = __builtin_shuffle(__builtin_shuffle(v.z, v.x, m64x4{2, 7, 2, 3}), v.y, m64x4{0, 1, 7, 3});
  simd::store(d, r0);
  simd::store(d + 4, r1);
  simd::store(d + 8, r2);
}

/// std::copysign lane by lane: the magnitude of x, the sign of s.
template <class F>
RODPILE_ALWAYS_INLINE F copysign(F x, F s) {
  simd::mask_of<F> bx, bs;
  std::memcpy(&bx, &x, sizeof bx);
  std::memcpy(&bs, &s, sizeof bs);
  const std::int64_t sign = std::numeric_limits<std::int64_t>::min();
  bx = (bx & ~sign) | (bs & sign);
  std::memcpy(&x, &bx, sizeof x);
  return x;
}
RODPILE_ALWAYS_INLINE simd::f64x8 copysign(const simd::f64x8& x, const simd::f64x8& s) {
  return {copysign(x.a, s.a), copysign(x.b, s.b)};
}

/// True when some lane of m is set.
template <class M>
RODPILE_ALWAYS_INLINE bool any(M m) {
  std::int64_t a = 0;
  for (int l = 0; l < static_cast<int>(sizeof(M) / sizeof(std::int64_t)); ++l) a |= m[l];
  return a != 0;
}
RODPILE_ALWAYS_INLINE bool any(const simd::m64x8& m) { return any(m.a | m.b); }

/// nearest_int (core/box.hpp) lane by lane, the same operations in the same order; lanes beyond
/// 2^51 (or NaN) take std::nearbyint as there.
template <class F>
RODPILE_ALWAYS_INLINE F nearest_int(F x) {
  const F magic = splat<F>(6755399441055744.0);
  F r = copysign((x + magic) - magic, x);
  const auto big = ~(simd::fabs(x) < splat<F>(2251799813685248.0));
  if (any(big)) [[unlikely]]
    for (int l = 0; l < simd::kWidth<F>; ++l)
      if (big[l]) r[l] = std::nearbyint(x[l]);
  return r;
}
RODPILE_ALWAYS_INLINE simd::f64x8 nearest_int(const simd::f64x8& x) {
  return {nearest_int(x.a), nearest_int(x.b)};
}

/// pair::MinImage::operator() lane by lane.
template <class F>
RODPILE_ALWAYS_INLINE simd::V3T<F> min_image(const pair::MinImage& mi, simd::V3T<F> d) {
  if (mi.p[0]) d.x = d.x - splat<F>(mi.len[0]) * nearest_int(d.x * splat<F>(mi.inv[0]));
  if (mi.p[1]) d.y = d.y - splat<F>(mi.len[1]) * nearest_int(d.y * splat<F>(mi.inv[1]));
  if (mi.p[2]) d.z = d.z - splat<F>(mi.len[2]) * nearest_int(d.z * splat<F>(mi.inv[2]));
  return d;
}

/// Square root of each lane. The AVX2 variants (kAvx, only ever inlined into a function with
/// target("avx2")) take one 256-bit vsqrtpd instead of simd::sqrt's two 128-bit halves: the same
/// correctly rounded lanes at half the issue cost. Inline asm, because an AVX intrinsic cannot be
/// inlined into this helper, which has no target attribute.
template <bool kAvx>
RODPILE_ALWAYS_INLINE f64x4 sqrt(f64x4 x) {
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  if constexpr (kAvx) {
    f64x4 r;
    asm("vsqrtpd %1, %0" : "=x"(r) : "x"(x));
    return r;
  }
#endif
  return simd::sqrt(x);
}
template <bool kAvx>
RODPILE_ALWAYS_INLINE simd::f64x8 sqrt(const simd::f64x8& x) {
  return {sqrt<kAvx>(x.a), sqrt<kAvx>(x.b)};
}

/// Lanes 4g .. 4g+3 of x (g = 0, 1).
RODPILE_ALWAYS_INLINE f64x4 quarter(f64x4 x, int /*g*/) { return x; }
RODPILE_ALWAYS_INLINE f64x4 quarter(const simd::f64x8& x, int g) { return g == 0 ? x.a : x.b; }
RODPILE_ALWAYS_INLINE m64x4 quarter(m64x4 x, int /*g*/) { return x; }
RODPILE_ALWAYS_INLINE m64x4 quarter(const simd::m64x8& x, int g) { return g == 0 ? x.a : x.b; }

}  // namespace rodpile::lanes
