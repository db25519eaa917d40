#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "core/state.hpp"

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
