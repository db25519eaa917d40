#pragma once
// Double lanes for the engine's batched kernels (engine/pair_batch.cpp, engine/rod_pass.cpp), on
// GCC's vector extensions: the compiler emits one AVX2 instruction or two SSE2 ones per
// operation of four lanes, whichever the function is compiled for. Eight lanes (f64x8) are two
// four-lane halves per operation: two independent dependency chains side by side, which a
// latency-bound kernel needs (the pair kernel's chain of divisions and square roots is longer
// than the out-of-order window can look ahead). Every operation is the IEEE one of the scalar
// code, lane by lane, and V3T mirrors Vec3's operators term for term (same order of additions),
// so a lane gives the same bits as the scalar expression it copies. No FMA: a fused multiply-add
// rounds once instead of twice and would break that equality.
#include <cstdint>
#include <cstring>

#include "core/always_inline.hpp"

#if defined(__SSE2__)
#include <emmintrin.h>
#else
#include <cmath>
#endif

namespace rodpile::simd {

using f64x4 = double __attribute__((vector_size(32)));
using m64x4 = std::int64_t __attribute__((vector_size(32)));  // comparison result: -1 true, 0 false

/// Eight lanes as two four-lane halves. A struct rather than a 64-byte GCC vector: on AVX2 that
/// vector type has no register and lives on the stack (3x slower), the two halves stay in
/// registers.
struct m64x8 {
  m64x4 a, b;
  std::int64_t operator[](int l) const { return l < 4 ? a[l] : b[l - 4]; }
};
struct f64x8 {
  f64x4 a, b;
  double operator[](int l) const { return l < 4 ? a[l] : b[l - 4]; }
};
#define RODPILE_SIMD_OP8(R, OP) \
  RODPILE_ALWAYS_INLINE R operator OP(const f64x8& x, const f64x8& y) { return {x.a OP y.a, x.b OP y.b}; }
RODPILE_SIMD_OP8(f64x8, +)
RODPILE_SIMD_OP8(f64x8, -)
RODPILE_SIMD_OP8(f64x8, *)
RODPILE_SIMD_OP8(f64x8, /)
RODPILE_SIMD_OP8(m64x8, <)
RODPILE_SIMD_OP8(m64x8, <=)
RODPILE_SIMD_OP8(m64x8, >)
RODPILE_SIMD_OP8(m64x8, >=)
RODPILE_SIMD_OP8(m64x8, ==)
#undef RODPILE_SIMD_OP8
RODPILE_ALWAYS_INLINE f64x8 operator-(const f64x8& x) { return {-x.a, -x.b}; }
RODPILE_ALWAYS_INLINE m64x8 operator&(const m64x8& x, const m64x8& y) { return {x.a & y.a, x.b & y.b}; }
RODPILE_ALWAYS_INLINE m64x8 operator|(const m64x8& x, const m64x8& y) { return {x.a | y.a, x.b | y.b}; }
RODPILE_ALWAYS_INLINE m64x8 operator~(const m64x8& x) { return {~x.a, ~x.b}; }
RODPILE_ALWAYS_INLINE m64x8& operator|=(m64x8& x, const m64x8& y) { return x = x | y; }

/// Lanes of a vector type, and the mask type its comparisons give.
template <class F>
inline constexpr int kWidth = static_cast<int>(sizeof(F) / sizeof(double));
template <class F>
using mask_of = decltype(F{} < F{});

template <class F = f64x4>
RODPILE_ALWAYS_INLINE F splat(double x) {
  if constexpr (kWidth<F> == 4)
    return F{x, x, x, x};
  else
    return F{f64x4{x, x, x, x}, f64x4{x, x, x, x}};
}
RODPILE_ALWAYS_INLINE f64x4 load(const double* p) {
  f64x4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
RODPILE_ALWAYS_INLINE void store(double* p, f64x4 v) { std::memcpy(p, &v, sizeof v); }
RODPILE_ALWAYS_INLINE void store(std::int64_t* p, m64x4 v) { std::memcpy(p, &v, sizeof v); }

/// m ? a : b, lane by lane.
template <class M, class F>
RODPILE_ALWAYS_INLINE F select(M m, F a, F b) {
  return m ? a : b;
}
RODPILE_ALWAYS_INLINE f64x8 select(const m64x8& m, const f64x8& x, const f64x8& y) {
  return {m.a ? x.a : y.a, m.b ? x.b : y.b};
}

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
RODPILE_ALWAYS_INLINE f64x8 sqrt(const f64x8& x) { return {sqrt(x.a), sqrt(x.b)}; }

/// |x| of each lane (as std::fabs: clears the sign bit).
template <class F>
RODPILE_ALWAYS_INLINE F fabs(F x) {
  mask_of<F> bits;
  std::memcpy(&bits, &x, sizeof bits);
  bits &= std::int64_t{0x7fffffffffffffff};
  std::memcpy(&x, &bits, sizeof x);
  return x;
}
RODPILE_ALWAYS_INLINE f64x8 fabs(const f64x8& x) { return {fabs(x.a), fabs(x.b)}; }

/// A 3-vector of lanes; the operators are Vec3's, term for term.
template <class F>
struct V3T {
  F x, y, z;
};
using V3 = V3T<f64x4>;
template <class F>
RODPILE_ALWAYS_INLINE V3T<F> operator+(const V3T<F>& a, const V3T<F>& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
template <class F>
RODPILE_ALWAYS_INLINE V3T<F> operator-(const V3T<F>& a, const V3T<F>& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
template <class F>
RODPILE_ALWAYS_INLINE V3T<F> operator-(const V3T<F>& a) {
  return {-a.x, -a.y, -a.z};
}
template <class F>
RODPILE_ALWAYS_INLINE V3T<F> operator*(const F& s, const V3T<F>& a) {
  return {s * a.x, s * a.y, s * a.z};
}
template <class F>
RODPILE_ALWAYS_INLINE V3T<F> operator/(const V3T<F>& a, const F& s) {
  return {a.x / s, a.y / s, a.z / s};
}
template <class F>
RODPILE_ALWAYS_INLINE F dot(const V3T<F>& a, const V3T<F>& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
template <class F>
RODPILE_ALWAYS_INLINE V3T<F> cross(const V3T<F>& a, const V3T<F>& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
template <class F>
RODPILE_ALWAYS_INLINE F norm2(const V3T<F>& a) {
  return dot(a, a);
}
template <class M, class F>
RODPILE_ALWAYS_INLINE V3T<F> select(M m, const V3T<F>& a, const V3T<F>& b) {
  return {select(m, a.x, b.x), select(m, a.y, b.y), select(m, a.z, b.z)};
}

}  // namespace rodpile::simd
