// The prepare stage at the paper's densities (issue 31), Release pass of the CI tier: the compress
// protocol at the smallest N the minimum image allows. The full-size forms are in
// val_prepare_slow.cpp. docs/validation.md, "Preparation and jamming".
#include <gtest/gtest.h>

#include "analysis/orientation.hpp"
#include "validation/prepare_cube.hpp"

using namespace rodpile;
using namespace rodpile::testing;

// The l = 10 and above-jamming cases run on 1 thread: beside other tests under ctest -j 2, two
// spinning OpenMP threads per small system stalled them past the 60 s limit (docs/validation.md,
// "Notes for the engine owners"); the l = 40 case keeps its 1-against-2-threads check.

// Issue 31's test case: l = 40 at the paper's phi0 = 0.1 at the smallest N the minimum image
// allows (L >= 2 (l + d) = 82: N = 1800 gives L = 83.2), largest overlap <= 1e-3 d, checked by the
// brute-force gap; the state is isotropic and the same for 1 and 2 threads, bit for bit.
TEST(Prepare, CompressReachesPaperDensityForL40WithoutOverlaps) {
  const Prepared p = compress_cube(40.0, 1800, 0.1, 11, 2);
  EXPECT_NEAR(phi_of(p.state), 0.1, 1e-12);
  EXPECT_EQ(p.rep.final_.stop, MinimizeStop::overlap);
  EXPECT_EQ(p.rep.phi_jam, 0.0);
  EXPECT_LE(p.rep.final_.max_overlap, 1e-3);
  EXPECT_GE(brute_smallest_gap(p.state), -1e-3);
  const analysis::OrientationStats o = analysis::orientation_stats(p.state, 10);
  EXPECT_LT(std::fabs(o.order_parameter()), 3 * o.order_parameter_error()) << o.order_parameter();
  // chi^2 of 10 bins against uniform, 9 degrees of freedom: 27.9 is its 0.999 quantile.
  EXPECT_LT(analysis::isotropy_chi2(o), 27.9);
  EXPECT_TRUE(same_bits(p.state, compress_cube(40.0, 1800, 0.1, 11, 1).state));
}

// l = 10 at phi0 = 0.40, N = 700, seed 1: just below the lowest seed's phi_J = 0.403 at this N
// (docs/validation.md, section 5, the jamming curve): overlaps <= 1e-3 d.
TEST(Prepare, CompressReachesHighDensityForL10) {
  const Prepared p = compress_cube(10.0, 700, 0.40, 1, 1);
  EXPECT_EQ(p.rep.final_.stop, MinimizeStop::overlap);
  EXPECT_GE(brute_smallest_gap(p.state), -1e-3);
  const analysis::OrientationStats o = analysis::orientation_stats(p.state, 10);
  EXPECT_LT(std::fabs(o.order_parameter()), 3 * o.order_parameter_error()) << o.order_parameter();
}

// Above jamming the protocol still ends at phi_target, in a jammed state that keeps its overlaps,
// and says where it jammed: no failure, no hang (the final minimisation is capped).
TEST(Prepare, CompressAboveJammingEndsWithItsResidual) {
  const Prepared p = compress_cube(5.0, 300, 0.62, 2, 1, 5000, 5000);
  EXPECT_NEAR(phi_of(p.state), 0.62, 1e-12);
  EXPECT_GT(p.rep.phi_jam, 0.4);
  EXPECT_LT(p.rep.phi_jam, 0.62);
  EXPECT_GT(p.rep.final_.max_overlap, 1e-3);
  EXPECT_GT(p.rep.final_.energy, 0.0);
  EXPECT_NE(p.rep.final_.stop, MinimizeStop::overlap);
}
