#pragma once
// Four double lanes for the batched pair kernel (engine/pair_batch.cpp), on GCC's vector
// extensions: the compiler emits one AVX2 instruction or two SSE2 ones per operation, whichever
// the function is compiled for. Every operation is the IEEE one of the scalar code, lane by
// lane, and V3 mirrors Vec3's operators term for term (same order of additions), so a lane gives
// the same bits as the scalar expression it copies. No FMA: a fused multiply-add rounds once
// instead of twice and would break that equality.
#include <cstdint>
#include <cstring>

#include "core/always_inline.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#else
#include <cmath>
#endif

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // vectors by value: every function here is inlined
#endif

namespace rodpile::simd {

inline constexpr int kLanes = 4;
using f64x4 = double __attribute__((vector_size(32)));
using m64x4 = std::int64_t __attribute__((vector_size(32)));  // comparison result: -1 true, 0 false

RODPILE_ALWAYS_INLINE f64x4 splat(double x) { return f64x4{x, x, x, x}; }
RODPILE_ALWAYS_INLINE f64x4 load(const double* p) {
  f64x4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
RODPILE_ALWAYS_INLINE void store(double* p, f64x4 v) { std::memcpy(p, &v, sizeof v); }
RODPILE_ALWAYS_INLINE void store(std::int64_t* p, m64x4 v) { std::memcpy(p, &v, sizeof v); }

/// m ? a : b, lane by lane.
RODPILE_ALWAYS_INLINE f64x4 select(m64x4 m, f64x4 a, f64x4 b) { return m ? a : b; }

/// Correctly rounded square root of each lane (as std::sqrt).
RODPILE_ALWAYS_INLINE f64x4 sqrt(f64x4 x) {
#if defined(__SSE2__)
  const __m128d lo = _mm_sqrt_pd(__m128d{x[0], x[1]});
  const __m128d hi = _mm_sqrt_pd(__m128d{x[2], x[3]});
  return f64x4{lo[0], lo[1], hi[0], hi[1]};
#else
  return f64x4{std::sqrt(x[0]), std::sqrt(x[1]), std::sqrt(x[2]), std::sqrt(x[3])};
#endif
}

/// |x| of each lane (as std::fabs: clears the sign bit).
RODPILE_ALWAYS_INLINE f64x4 fabs(f64x4 x) {
  m64x4 bits;
  std::memcpy(&bits, &x, sizeof bits);
  bits &= std::int64_t{0x7fffffffffffffff};
  std::memcpy(&x, &bits, sizeof x);
  return x;
}

/// A 3-vector of four lanes; the operators are Vec3's, term for term.
struct V3 {
  f64x4 x, y, z;
};
RODPILE_ALWAYS_INLINE V3 operator+(const V3& a, const V3& b) { return {a.x + b.x, a.y + b.y, a.z + b.z}; }
RODPILE_ALWAYS_INLINE V3 operator-(const V3& a, const V3& b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
RODPILE_ALWAYS_INLINE V3 operator-(const V3& a) { return {-a.x, -a.y, -a.z}; }
RODPILE_ALWAYS_INLINE V3 operator*(f64x4 s, const V3& a) { return {s * a.x, s * a.y, s * a.z}; }
RODPILE_ALWAYS_INLINE V3 operator/(const V3& a, f64x4 s) { return {a.x / s, a.y / s, a.z / s}; }
RODPILE_ALWAYS_INLINE f64x4 dot(const V3& a, const V3& b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
RODPILE_ALWAYS_INLINE V3 cross(const V3& a, const V3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
RODPILE_ALWAYS_INLINE f64x4 norm2(const V3& a) { return dot(a, a); }
RODPILE_ALWAYS_INLINE V3 select(m64x4 m, const V3& a, const V3& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}

}  // namespace rodpile::simd

#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif
