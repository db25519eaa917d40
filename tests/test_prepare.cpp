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

using namespace rodpile;

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Independent O(N^2) reference: min over pairs of backbone distance - d, minimum image by an
/// explicit search over the 27 periodic images (no Box::minimum_image).
double brute_smallest_gap(const State& st) {
  const double h = st.shape.half_length();
  double best = 1e300;
  for (std::size_t i = 0; i < st.size(); ++i)
    for (std::size_t j = i + 1; j < st.size(); ++j)
      for (int a = -1; a <= 1; ++a)
        for (int b = -1; b <= 1; ++b)
          for (int c = -1; c <= 1; ++c) {
            const Vec3 shift{a * st.box.length(0), b * st.box.length(1), c * st.box.length(2)};
            const SegmentClosest q =
                closest_points(st.pos[i], st.axis(i), h, st.pos[j] + shift, st.axis(j), h);
            best = std::min(best, std::sqrt(q.dist2) - st.shape.diameter);
          }
  return best;
}

double phi_of(const State& st) {
  return static_cast<double>(st.size()) * st.shape.volume() / st.box.volume();
}

bool same_bits(const State& a, const State& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double va[7] = {a.pos[i].x,  a.pos[i].y,  a.pos[i].z, a.quat[i].w,
                          a.quat[i].x, a.quat[i].y, a.quat[i].z};
    const double vb[7] = {b.pos[i].x,  b.pos[i].y,  b.pos[i].z, b.quat[i].w,
                          b.quat[i].x, b.quat[i].y, b.quat[i].z};
    if (std::memcmp(va, vb, sizeof va) != 0) return false;
  }
  return true;
}

/// The runner's compress protocol on the library calls: RSA at phi_start in the box scaled up from
/// the cube of edge L at phi_target, then compress_to.
struct Prepared {
  State state;
  CompressReport rep;
};
Prepared compress_cube(double l, std::int64_t n, double phi_target, std::uint64_t seed, int threads,
                       std::int64_t step_max_steps = 20000, std::int64_t max_steps = 200000) {
  const RodShape shape = RodShape::uniform(1.0, l, 1.0);
  const double L = std::cbrt(static_cast<double>(n) * shape.volume() / phi_target);
  const double phi_start = std::min(phi_target, random_contact_phi(shape, 3.0));
  const double s = std::cbrt(phi_target / phi_start);
  ForceField ff;
  ff.pair = ContactParams{1.0, 2.0 / 7.0, 0.5, 0.5, 0.1, 0.01, true};  // minimize() drops all but k_n
  EngineOptions opt;
  opt.threads = threads;
  Simulation sim(rsa_rods(n, s * L, s * L, s * L, shape, seed), ff, opt);
  CompressSettings cs;
  cs.phi_target = phi_target;
  cs.step.max_steps = step_max_steps;
  cs.final_.max_steps = max_steps;
  cs.target_lengths = Vec3{L, L, L};
  Prepared p;
  p.rep = compress_to(sim, cs);
  p.state = sim.state();
  return p;
}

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

// l = 10 at phi0 = 0.36 (the highest density this protocol reaches without overlaps at small N
// with a margin over the seed spread; docs/validation.md, jamming curve): overlaps <= 1e-3 d.
TEST(Prepare, CompressReachesHighDensityForL10) {
  const Prepared p = compress_cube(10.0, 600, 0.36, 5, 2);
  EXPECT_EQ(p.rep.final_.stop, MinimizeStop::overlap);
  EXPECT_GE(brute_smallest_gap(p.state), -1e-3);
  const analysis::OrientationStats o = analysis::orientation_stats(p.state, 10);
  EXPECT_LT(std::fabs(o.order_parameter()), 3 * o.order_parameter_error()) << o.order_parameter();
}

// Above jamming the protocol still ends at phi_target, in a jammed state that keeps its overlaps,
// and says where it jammed: no failure, no hang (the final minimisation is capped).
TEST(Prepare, CompressAboveJammingEndsWithItsResidual) {
  const Prepared p = compress_cube(5.0, 300, 0.62, 2, 2, 5000, 5000);
  EXPECT_NEAR(phi_of(p.state), 0.62, 1e-12);
  EXPECT_GT(p.rep.phi_jam, 0.4);
  EXPECT_LT(p.rep.phi_jam, 0.62);
  EXPECT_GT(p.rep.final_.max_overlap, 1e-3);
  EXPECT_GT(p.rep.final_.energy, 0.0);
  EXPECT_NE(p.rep.final_.stop, MinimizeStop::overlap);
}
