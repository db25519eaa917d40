#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "core/state.hpp"
#include "physics/rigid_body.hpp"

using namespace rodpile;

// Uniform solid spherocylinder, m = 1, d = 1: values from docs/physics-reference (I_perp, I_par)
// cross-checked by the sphere limit I = (2/5) m r^2 = 0.1.
TEST(RodShape, InertiaMatchesClosedForm) {
  const RodShape s0 = RodShape::uniform(1.0, 0.0, 1.0);
  EXPECT_NEAR(s0.inertia_perp, 0.1, 1e-14);
  EXPECT_NEAR(s0.inertia_axial, 0.1, 1e-14);
  EXPECT_EQ(s0.inertia_axial, s0.inertia_perp);  // exactly: a sphere is a spherical top
  const RodShape s40 = RodShape::uniform(1.0, 40.0, 1.0);
  EXPECT_NEAR(s40.inertia_perp, 137.9, 0.05);
  EXPECT_NEAR(s40.inertia_axial, 0.1246, 5e-4);
  const RodShape s10 = RodShape::uniform(1.0, 10.0, 1.0);
  EXPECT_NEAR(s10.inertia_perp, 9.557, 2e-3);
  EXPECT_NEAR(s10.volume(), 8.378, 1e-3);
}

// omega = I^-1 L must invert L = I omega for an arbitrary orientation.
TEST(State, OmegaAngmomRoundTrip) {
  State st;
  st.shape = RodShape::uniform(1.0, 10.0, 1.0);
  st.add_rod(0, {0, 0, 0}, quat_from_axis(Vec3{0.3, -0.4, 0.866} / norm(Vec3{0.3, -0.4, 0.866})));
  const Vec3 w{0.2, -0.7, 1.3};
  st.angmom[0] = st.angmom_from_omega(0, w);
  const Vec3 w2 = st.omega(0);
  EXPECT_NEAR(w2.x, w.x, 1e-13);
  EXPECT_NEAR(w2.y, w.y, 1e-13);
  EXPECT_NEAR(w2.z, w.z, 1e-13);
}

// nearest_int replaces std::nearbyint in the minimum image; it must agree bitwise (ties to even,
// the sign of zero aside) over the range the engine uses and fall back beyond 2^51.
TEST(Box, NearestIntIsNearbyint) {
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(-3.0, 3.0);
  for (int k = 0; k < 100000; ++k) {
    const double x = U(rng);
    ASSERT_EQ(nearest_int(x), std::nearbyint(x)) << x;
    ASSERT_EQ(std::signbit(nearest_int(x)), std::signbit(std::nearbyint(x))) << x;
  }
  for (double x : {-0.0, -0.3, -0.5, 0.0, 0.3, 0.5})  // the sign of a zero result too
    EXPECT_EQ(std::signbit(nearest_int(x)), std::signbit(std::nearbyint(x))) << x;
  for (double x : {0.5, 1.5, 2.5, -0.5, -1.5, -2.5, 0.49999999999999994, 1e-300, -1e-300, 4503599627370495.5,
                   -4503599627370497.0, 1e300, -1e300})
    EXPECT_EQ(nearest_int(x), std::nearbyint(x)) << x;
  EXPECT_TRUE(std::isnan(nearest_int(std::nan(""))));
  Box b;
  b.hi = {10, 10, 10};
  // 6/10 rounds to 1; -5/10 = -0.5 ties to 0 (even); 15/10 = 1.5 ties to 2 (even).
  const Vec3 d = b.minimum_image(Vec3{6.0, -5.0, 15.0});
  EXPECT_EQ(d.x, -4.0);
  EXPECT_EQ(d.y, -5.0);
  EXPECT_EQ(d.z, -5.0);
}

// quat_from_rotation_vector takes Taylor series for half-angles up to kSmallHalfAngle. They must
// agree with libm's cos(x) and sin(x)/x to a relative 2^-52 (1-2 ulp) over that range, including the
// smallest angles and the switch point, and the rotation must stay a unit quaternion.
TEST(Quat, SmallAngleSeriesMatchLibm) {
  const double ulp = std::ldexp(1.0, -52);
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<double> xs = {
      1e-150, 1e-12, 1e-8, 1e-4, 1e-3, 0.01, 0.03, kSmallHalfAngle, std::nextafter(kSmallHalfAngle, 0.0)};
  for (int k = 0; k < 20000; ++k) xs.push_back(kSmallHalfAngle * U(rng));
  for (int k = 0; k < 2000; ++k) xs.push_back(kSmallHalfAngle * std::pow(10.0, -12.0 * U(rng)));
  for (const double x : xs) {
    double c, sinc;
    small_angle_cos_sinc(x, c, sinc);
    const double c_ref = std::cos(x), sinc_ref = std::sin(x) / x;
    ASSERT_LE(std::fabs(c - c_ref), ulp * c_ref) << "cos at x = " << x;
    ASSERT_LE(std::fabs(sinc - sinc_ref), ulp * sinc_ref) << "sin x / x at x = " << x;
  }
  // The quaternion itself, on both sides of the switch: half-angle, axis and unit norm.
  const Vec3 axis = Vec3{0.3, -0.4, 0.866} / norm(Vec3{0.3, -0.4, 0.866});
  for (const double a :
       {1e-9, 0.02, 2 * kSmallHalfAngle, std::nextafter(2 * kSmallHalfAngle, 1.0), 0.5, 3.0}) {
    const Quat q = quat_from_rotation_vector(a * axis);
    EXPECT_NEAR(q.w, std::cos(0.5 * a), 4 * ulp) << a;
    const Vec3 v = Vec3{q.x, q.y, q.z} / std::sin(0.5 * a);
    EXPECT_NEAR(v.x, axis.x, 1e-14) << a;
    EXPECT_NEAR(v.y, axis.y, 1e-14) << a;
    EXPECT_NEAR(v.z, axis.z, 1e-14) << a;
    EXPECT_NEAR(norm(q), 1.0, 4 * ulp) << a;
  }
}

// free_rotation skips the spin factor of a sphere (spin rate exactly 0). The shortcut must give
// the general formula's quaternion, normalized(ql * q * qb) with qb = exp(0) = 1, exactly (== on
// every component, which lets zeros differ in sign), also with angular momenta whose rotation takes
// libm's branch; for a rod (spin rate != 0) the spin must still act.
TEST(FreeRotation, SphereShortcutIsTheGeneralFormula) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  const RodShape s = RodShape::uniform(1.0, 0.0, 1.0);
  const double inv_iperp = 1.0 / s.inertia_perp, spin = 1.0 / s.inertia_axial - 1.0 / s.inertia_perp;
  ASSERT_EQ(spin, 0.0);
  for (int k = 0; k < 20000; ++k) {
    const Quat q = normalized(Quat{U(rng), U(rng), U(rng), U(rng)});
    const double scale = k % 4 == 0 ? 10.0 : 0.1;  // half-angles beyond kSmallHalfAngle in a quarter
    const Vec3 L = scale * Vec3{U(rng), U(rng), U(rng)};
    const double dt = 0.01;
    const Quat got = free_rotation(q, L, inv_iperp, spin, dt);
    const Quat ql = quat_from_rotation_vector((dt * inv_iperp) * L);
    const Quat qb = quat_from_rotation_vector(Vec3{0, 0, dt * spin * dot(L, axis_of(q))});
    ASSERT_EQ(qb.w, 1.0);
    const Quat want = normalized(ql * q * qb);
    ASSERT_EQ(got.w, want.w) << k;
    ASSERT_EQ(got.x, want.x) << k;
    ASSERT_EQ(got.y, want.y) << k;
    ASSERT_EQ(got.z, want.z) << k;
  }
  // A rod's spin about its own axis: the axis is unchanged by it, the quaternion is not.
  const Quat q0 = normalized(Quat{0.9, 0.1, -0.3, 0.2});
  const Vec3 u0 = axis_of(q0);
  const Quat spun = free_rotation(q0, 0.5 * u0, 0.0, 2.0, 0.01);
  EXPECT_NEAR(norm(axis_of(spun) - u0), 0.0, 1e-15);
  EXPECT_GT(std::fabs(spun.w - q0.w) + std::fabs(spun.x - q0.x), 1e-4);
}
