// The preparation protocols (src/protocol/prepare.hpp): random sequential addition, affine
// compression with FIRE, their overlap bound, isotropy and determinism; the orientation order
// parameters they report.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

#include "analysis/orientation.hpp"
#include "geometry/segment_distance.hpp"
#include "protocol/generate.hpp"
#include "protocol/prepare.hpp"
#include "validation/prepare_cube.hpp"

using namespace rodpile;
using namespace rodpile::testing;

namespace {
constexpr double kPi = 3.14159265358979323846;
}  // namespace

// Onsager's excluded volume: spheres (l = 0) exclude a sphere of radius d, (4 pi / 3) d^3;
// long rods approach (pi / 2) d l^2, i.e. v_ex / v_p -> 2 l / d (Philipse's 2 alpha).
TEST(Prepare, ExcludedVolumeLimits) {
  EXPECT_DOUBLE_EQ(excluded_volume(RodShape::uniform(1.0, 0.0, 1.0)), 4.0 * kPi / 3.0);
  const RodShape r = RodShape::uniform(1.0, 1e4, 1.0);
  EXPECT_NEAR(excluded_volume(r) / r.volume() / (2.0 * 1e4), 1.0, 1e-3);
  // l = 40 by hand: 4.18879 + 251.327 + 2513.27 = 2768.79.
  EXPECT_NEAR(excluded_volume(RodShape::uniform(1.0, 40.0, 1.0)), 2768.79, 0.01);
  EXPECT_NEAR(random_contact_phi(RodShape::uniform(1.0, 40.0, 1.0), 10.0), 10 * 31.9395 / 2768.79, 1e-5);
}

// The cell grid's smallest gap equals the O(N^2) search over explicit images, for overlapping
// random placements of long and short rods (the grid must see every pair that touches).
TEST(Prepare, SmallestGapMatchesBruteForce) {
  for (double l : {0.0, 3.0, 12.0}) {
    const RodShape shape = RodShape::uniform(1.0, l, 1.0);
    const double L = 2.0 * l + 8.0;
    const State st = random_rods(150, L, L, 1.3 * L, shape, 7);
    EXPECT_DOUBLE_EQ(smallest_gap(st), brute_smallest_gap(st)) << "l = " << l;
  }
}

// RSA places no two rods closer than d (checked by brute force), reproduces a seed bitwise and
// leaves an isotropic set (1 - 3 <cos^2> within 3 standard errors of 0).
TEST(Prepare, RandomSequentialAdditionHasNoOverlapsAndIsIsotropic) {
  const RodShape shape = RodShape::uniform(1.0, 10.0, 1.0);
  const std::int64_t n = 400;
  const double phi = random_contact_phi(shape, 3.0);
  const double L = std::cbrt(n * shape.volume() / phi);
  std::int64_t trials = 0;
  const State a = rsa_rods(n, L, L, L, shape, 3, 1000000, &trials);
  ASSERT_EQ(a.size(), static_cast<std::size_t>(n));
  EXPECT_GE(brute_smallest_gap(a), 0.0);
  // Trials per rod rise from 1 to about exp(3) at the end; the mean is well below exp(3) ~ 20.
  EXPECT_GT(trials, n);
  EXPECT_LT(trials, 20 * n);
  EXPECT_TRUE(same_bits(a, rsa_rods(n, L, L, L, shape, 3)));
  EXPECT_FALSE(same_bits(a, rsa_rods(n, L, L, L, shape, 4)));
  const analysis::OrientationStats o = analysis::orientation_stats(a, 10);
  EXPECT_LT(std::fabs(o.order_parameter()), 3 * o.order_parameter_error());
}

TEST(Prepare, RandomSequentialAdditionReportsAnUnreachableDensity) {
  const RodShape shape = RodShape::uniform(1.0, 0.0, 1.0);
  // 100 spheres in a 4 d cube: phi = 0.82, above close packing; RSA must give up with a message.
  try {
    rsa_rods(100, 4, 4, 4, shape, 1, 2000);
    FAIL() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("prepare.phi_start"), std::string::npos) << e.what();
  }
}

// S = largest eigenvalue of <(3uu - I)/2>: 1 for parallel axes, 0 for the six axis directions in
// equal numbers, 1/4 for axes split evenly between x and y (Q = diag(1/4, 1/4, -1/2)).
TEST(Prepare, NematicOrderAnalyticCases) {
  EXPECT_NEAR(analysis::nematic_order({{0, 0, 1}, {0, 0, -1}, {0, 0, 2}}), 1.0, 1e-12);
  EXPECT_NEAR(analysis::nematic_order({{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}}),
              0.0, 1e-12);
  EXPECT_NEAR(analysis::nematic_order({{1, 0, 0}, {0, 1, 0}}), 0.25, 1e-12);
  // A tilted director: the value does not depend on the frame.
  const double c = std::cos(0.3), s = std::sin(0.3);
  EXPECT_NEAR(analysis::nematic_order({{c, s, 0}, {-s, c, 0}}), 0.25, 1e-12);
}

// The compress protocol under every build (the sanitizers included): l = 5 at phi0 = 0.45, a
// modest density, N = 300 (L = 14.4 >= 2 (l + d + skin); above the engine's serial cut-off of 256 rods, so 2
// threads really run); no overlap above 1e-3 d (brute force), same bits for 1 and 2 threads. The paper's
// densities are in tests/validation/val_prepare_short.cpp (Release) and _slow.
TEST(Prepare, CompressSmallCaseIsCleanAndThreadInvariant) {
  const Prepared p = compress_cube(5.0, 300, 0.45, 3, 2);
  EXPECT_NEAR(phi_of(p.state), 0.45, 1e-12);
  EXPECT_EQ(p.rep.final_.stop, MinimizeStop::overlap);
  EXPECT_EQ(p.rep.phi_jam, 0.0);
  EXPECT_GE(brute_smallest_gap(p.state), -1e-3);
  EXPECT_GT(p.rep.steps.size(), 10u);  // from phi_start = 3 v_p / v_ex = 0.16 in 2 % steps
  EXPECT_TRUE(same_bits(p.state, compress_cube(5.0, 300, 0.45, 3, 1).state));
}
