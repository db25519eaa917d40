#include "engine/rod_pass.hpp"

#include "core/simd.hpp"
#include "engine/lanes.hpp"

namespace rodpile::rodpass {

namespace {

using simd::f64x4;
using simd::m64x4;
using simd::select;
using simd::splat;
using simd::V3;

/// Four quaternions as lanes; the operators are Quat's, term for term.
struct Q4 {
  f64x4 w, x, y, z;
};

RODPILE_ALWAYS_INLINE Q4 operator*(const Q4& a, const Q4& b) {
  return {a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z, a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
          a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x, a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w};
}

/// Four consecutive quaternions (32 bytes each) as lanes, and back.
RODPILE_ALWAYS_INLINE Q4 load_quats(const Quat* q) {
  const f64x4 r[4] = {simd::load(&q[0].w), simd::load(&q[1].w), simd::load(&q[2].w), simd::load(&q[3].w)};
  f64x4 c[4];
  lanes::transpose(r, c);
  return {c[0], c[1], c[2], c[3]};
}
RODPILE_ALWAYS_INLINE void store_quats(Quat* q, const Q4& v) {
  f64x4 r[4];
  lanes::transpose({v.w, v.x, v.y, v.z}, r);
  for (int l = 0; l < 4; ++l) simd::store(&q[l].w, r[l]);
}

/// normalized(q), lane by lane.
template <bool kAvx>
RODPILE_ALWAYS_INLINE Q4 normalized(const Q4& q) {
  const f64x4 n = lanes::sqrt<kAvx>(q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z);
  return {q.w / n, q.x / n, q.y / n, q.z / n};
}

/// axis_of(q), lane by lane.
RODPILE_ALWAYS_INLINE V3 axis_of(const Q4& q) {
  const f64x4 two = splat(2.0);
  return {two * (q.x * q.z + q.w * q.y), two * (q.y * q.z - q.w * q.x),
          splat(1.0) - two * (q.x * q.x + q.y * q.y)};
}

/// quat_from_rotation_vector(phi) on the lanes whose half-angle takes the Taylor series (or is
/// below 1e-300); the others (libm's sin and cos, NaN) are marked in libm.
template <bool kAvx>
RODPILE_ALWAYS_INLINE Q4 rotation(const V3& phi, m64x4& libm) {
  const f64x4 a = lanes::sqrt<kAvx>(simd::dot(phi, phi));
  const m64x4 tiny = a < splat(1e-300);
  const f64x4 x = splat(0.5) * a;
  libm |= ~tiny & ~(x <= splat(kSmallHalfAngle));
  // small_angle_cos_sinc(x, c, sinc)
  const f64x4 x2 = x * x;
  const f64x4 c =
      splat(1.0) +
      x2 * (splat(-1.0 / 2) + x2 * (splat(1.0 / 24) + x2 * (splat(-1.0 / 720) + x2 * splat(1.0 / 40320))));
  const f64x4 sinc =
      splat(1.0) +
      x2 * (splat(-1.0 / 6) + x2 * (splat(1.0 / 120) + x2 * (splat(-1.0 / 5040) + x2 * splat(1.0 / 362880))));
  const f64x4 s = splat(0.5) * sinc;
  const f64x4 zero = splat(0.0);
  return {select(tiny, splat(1.0), c), select(tiny, zero, s * phi.x), select(tiny, zero, s * phi.y),
          select(tiny, zero, s * phi.z)};
}

/// Rods k .. k+3 as rod_record. Lanes that need libm or a wrap (rare) take rod_record, from the
/// values still in memory: nothing of a group is stored before that is known.
template <bool kAvx>
RODPILE_ALWAYS_INLINE m64x4 four_rods(const RodPassArrays& a, std::size_t k, const Drift* g,
                                      const pair::MinImage& mi, double h, double limit) {
  State& in = *a.in;
  V3 x = lanes::load_vec3s(&in.pos[k]);
  V3 v = lanes::load_vec3s(&in.vel[k]);
  V3 L = lanes::load_vec3s(&in.angmom[k]);
  Q4 q = load_quats(&in.quat[k]);
  m64x4 scalar = splat(0.0) < splat(0.0);  // all false
  if (g != nullptr) {
    v = v + splat(g->hdt * g->inv_m) * lanes::load_vec3s(a.f + k);
    L = L + splat(g->hdt) * lanes::load_vec3s(a.t + k);
    x = x + splat(g->dt) * v;
    // free_rotation(q, L, inv_iperp, spin_rate, dt)
    const Q4 ql = rotation<kAvx>(splat(g->dt * g->inv_iperp) * L, scalar);
    if (g->spin_rate == 0.0) {
      q = normalized<kAvx>(ql * q);
    } else {
      const f64x4 lu = simd::dot(L, axis_of(q));
      const f64x4 zero = splat(0.0);
      const Q4 qb = rotation<kAvx>(V3{zero, zero, splat(g->dt * g->spin_rate) * lu}, scalar);
      q = normalized<kAvx>(ql * q * qb);
    }
    // wrap_rod: lanes outside the box on a periodic axis (or NaN) go to the scalar path
    const Box& b = in.box;
    const f64x4* const xc[3] = {&x.x, &x.y, &x.z};
    for (int ax = 0; ax < 3; ++ax) {
      if (!b.periodic[ax]) continue;
      const double lo = b.lo[ax], len = b.length(ax);
      scalar |= ~((*xc[ax] >= splat(lo)) & (*xc[ax] < splat(lo + len)));
    }
  }
  // rod_kin: the axis, and omega_from_angmom(shape, u, L)
  const V3 u = axis_of(q);
  const RodShape& sh = in.shape;
  const V3 w = L / splat(sh.inertia_perp) +
               (splat(1.0 / sh.inertia_axial - 1.0 / sh.inertia_perp) * simd::dot(L, u)) * u;
  // backbone_displacement(mi(x - ref_x), u - ref_u, h)
  const V3 dx = lanes::min_image(mi, x - lanes::load_vec3s(a.ref_x + k));
  f64x4 disp;
  if (h == 0.0) {
    disp = lanes::sqrt<kAvx>(simd::norm2(dx));
  } else {
    const V3 hdu = splat(h) * (u - lanes::load_vec3s(a.ref_u + k));
    const f64x4 da = lanes::sqrt<kAvx>(simd::norm2(dx + hdu)), db = lanes::sqrt<kAvx>(simd::norm2(dx - hdu));
    disp = select(da < db, db, da);
  }
  // The records: per rod three 32-byte rows (x.x x.y x.z u.x | u.y u.z v.x v.y | v.z w.x w.y w.z).
  f64x4 rows[3][4];
  lanes::transpose({x.x, x.y, x.z, u.x}, rows[0]);
  lanes::transpose({u.y, u.z, v.x, v.y}, rows[1]);
  lanes::transpose({v.z, w.x, w.y, w.z}, rows[2]);
  if (!lanes::any(scalar)) [[likely]] {
    if (g != nullptr) {
      lanes::store_vec3s(&in.pos[k], x);
      lanes::store_vec3s(&in.vel[k], v);
      lanes::store_vec3s(&in.angmom[k], L);
      store_quats(&in.quat[k], q);
    }
    for (int l = 0; l < 4; ++l)
      for (int r = 0; r < 3; ++r) simd::store(&a.kin[k + l].x.x + 4 * r, rows[r][l]);
    simd::store(a.disp + k, disp);
    return ~(disp <= splat(limit));
  }
  for (int l = 0; l < 4; ++l) {
    const std::size_t kl = k + static_cast<std::size_t>(l);
    if (scalar[l]) {
      rod_record(a, kl, g, mi, h);
      disp[l] = a.disp[kl];
      continue;
    }
    if (g != nullptr) {
      in.pos[kl] = {x.x[l], x.y[l], x.z[l]};
      in.vel[kl] = {v.x[l], v.y[l], v.z[l]};
      in.angmom[kl] = {L.x[l], L.y[l], L.z[l]};
      in.quat[kl] = {q.w[l], q.x[l], q.y[l], q.z[l]};
    }
    for (int r = 0; r < 3; ++r) simd::store(&a.kin[kl].x.x + 4 * r, rows[r][l]);
    a.disp[kl] = disp[l];
  }
  return ~(disp <= splat(limit));
}

template <bool kAvx>
RODPILE_ALWAYS_INLINE bool run_pass(const RodPassArrays& a, std::size_t k0, std::size_t k1, const Drift* g,
                                    const pair::MinImage& mi, double h, double limit) {
  m64x4 moved = splat(0.0) < splat(0.0);
  std::size_t k = k0;
  for (; k + 4 <= k1; k += 4) moved |= four_rods<kAvx>(a, k, g, mi, h, limit);
  bool any = lanes::any(moved);
  for (; k < k1; ++k) {
    rod_record(a, k, g, mi, h);
    if (!(a.disp[k] <= limit)) any = true;
  }
  return any;
}

#if defined(RODPILE_HAVE_AVX2_VARIANT)
// As pair_batch.cpp's batch_avx2: AVX2 without FMA, nothing contracted (-ffp-contract=off).
__attribute__((target("avx2"))) bool pass_avx2(const RodPassArrays& a, std::size_t k0, std::size_t k1,
                                               const Drift* g, const pair::MinImage& mi, double h,
                                               double limit) {
  return run_pass<true>(a, k0, k1, g, mi, h, limit);
}
#endif

bool pass_baseline(const RodPassArrays& a, std::size_t k0, std::size_t k1, const Drift* g,
                   const pair::MinImage& mi, double h, double limit) {
  return run_pass<false>(a, k0, k1, g, mi, h, limit);
}

}  // namespace

bool rod_pass(const RodPassArrays& a, std::size_t k0, std::size_t k1, const Drift* g,
              const pair::MinImage& mi, double h, double limit, pair::BatchIsa isa) {
#if defined(RODPILE_HAVE_AVX2_VARIANT)
  // (AVX-512 takes the AVX2 pass: in EVEX encoding it ran no faster, 0.98-1.02x)
  if (isa != pair::BatchIsa::kBaseline) return pass_avx2(a, k0, k1, g, mi, h, limit);
#endif
  (void)isa;
  return pass_baseline(a, k0, k1, g, mi, h, limit);
}

}  // namespace rodpile::rodpass
