#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include "neighbor/neighbor_list.hpp"

using namespace rodpile;

namespace {

using PairList = std::vector<std::pair<std::int32_t, std::int32_t>>;

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  for (;;) {
    const Vec3 v{g(rng), g(rng), g(rng)};
    const double n = norm(v);
    if (n > 1e-6) return v / n;
  }
}

/// n rods of length l, uniformly random centres in [lo - margin, hi + margin] per axis and
/// isotropic orientations (overlaps allowed).
State random_rods(int n, double l, const Vec3& lengths, std::array<bool, 3> periodic, std::uint64_t seed,
                  Vec3 margin = {0, 0, 0}) {
  State st;
  st.shape = RodShape::uniform(1.0, l, 1.0);
  st.box.lo = {0, 0, 0};
  st.box.hi = lengths;
  st.box.periodic = periodic;
  std::mt19937_64 rng(seed);
  for (int i = 0; i < n; ++i) {
    Vec3 x;
    for (int k = 0; k < 3; ++k) {
      std::uniform_real_distribution<double> u(-margin[k], lengths[k] + margin[k]);
      x[k] = u(rng);
    }
    st.add_rod(i, x, quat_from_axis(random_unit(rng)));
  }
  return st;
}

/// Number of rods giving packing fraction phi in volume V: N = phi V / v_rod,
/// v_rod = pi d^2 l / 4 + pi d^3 / 6.
int rods_for_phi(double phi, double l, double volume) {
  return static_cast<int>(std::lround(phi * volume / RodShape::uniform(1.0, l, 1.0).volume()));
}

Vec3 unit(const Vec3& v) { return v / norm(v); }

bool sorted_unique(const PairList& p) {
  for (std::size_t k = 0; k < p.size(); ++k) {
    if (p[k].first >= p[k].second) return false;
    if (k > 0 && !(p[k - 1] < p[k])) return false;
  }
  return true;
}

/// Both ways of building: the full broad phase at d + skin (outer margin 0) and the default
/// (for l >= 10 d a broad phase at d + skin + margin, refiltered).
void expect_matches_brute_force(const State& st, double skin, const char* label, double seg_len = 0) {
  const PairList ref = brute_force_pairs(st, st.shape.diameter + skin);
  EXPECT_TRUE(sorted_unique(ref)) << label;
  for (const double margin : {0.0, -1.0}) {
    NeighborList nl(skin);
    nl.set_segment_length(seg_len);
    nl.set_outer_margin(margin);
    nl.build(st);
    EXPECT_TRUE(sorted_unique(nl.pairs())) << label << " margin " << margin;
    EXPECT_EQ(nl.pairs().size(), ref.size()) << label << " margin " << margin;
    EXPECT_TRUE(nl.pairs() == ref) << label << " margin " << margin;
    std::printf("[%s, outer margin %.2f] N=%zu n_sub=%d cells=%dx%dx%d pairs/rod=%.2f candidates/rod=%.2f\n",
                label, nl.stats().outer_margin, st.size(), nl.stats().n_sub, nl.stats().cells[0],
                nl.stats().cells[1], nl.stats().cells[2], nl.stats().pairs_per_rod,
                nl.stats().candidates_per_rod);
  }
}

/// Independent reference for the squared distance of two segments c + s u, |s| <= h: a convex
/// quadratic on a rectangle is minimal either at the interior stationary point or on an edge,
/// and on an edge (one parameter fixed at +-h) the other parameter is the clamped projection.
double ref_segment_dist2(const Vec3& c1, const Vec3& u1, double h1, const Vec3& c2, const Vec3& u2,
                         double h2) {
  auto d2 = [&](double s, double t) { return norm2(c1 + s * u1 - c2 - t * u2); };
  auto clamp = [](double x, double h) { return std::max(-h, std::min(h, x)); };
  const Vec3 w = c1 - c2;
  const double b = dot(u1, u2), e1 = dot(u1, w), e2 = dot(u2, w);
  double best = std::numeric_limits<double>::infinity();
  const double den = 1.0 - b * b;
  if (den > 1e-12) {
    const double s = (b * e2 - e1) / den, t = (e2 - b * e1) / den;
    if (std::abs(s) <= h1 && std::abs(t) <= h2) best = d2(s, t);
  }
  for (double s : {-h1, h1}) best = std::min(best, d2(s, clamp(dot(c1 + s * u1 - c2, u2), h2)));
  for (double t : {-h2, h2}) best = std::min(best, d2(clamp(dot(c2 + t * u2 - c1, u1), h1), t));
  return best;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Exactness against the O(N^2) oracle. Random, overlapping rods with isotropic axes; packing
// fraction phi = N v_rod / V with v_rod = pi l/4 + pi/6 (d = 1). Equality is exact (same pair
// set, same order) because both sides use the same exact distance; the broad phase must never
// drop a pair.

TEST(NeighborList, MatchesBruteForceSpheres) {
  // l = 0, phi = 0.5, N = 2000 -> L = (N v / phi)^(1/3) ~ 12.8.
  const double L = std::cbrt(2000 * RodShape::uniform(1, 0, 1).volume() / 0.5);
  expect_matches_brute_force(random_rods(2000, 0.0, {L, L, L}, {true, true, true}, 1), 0.4, "l=0");
}

TEST(NeighborList, MatchesBruteForceShortRods) {
  // l = 1, phi = 0.4, N = 2000.
  const double L = std::cbrt(2000 * RodShape::uniform(1, 1, 1).volume() / 0.4);
  expect_matches_brute_force(random_rods(2000, 1.0, {L, L, L}, {true, true, true}, 2), 0.4, "l=1");
}

TEST(NeighborList, MatchesBruteForceL10) {
  // l = 10, box 3l = 30 wide, phi = 0.4 -> N ~ 1289.
  const double L = 30;
  const int n = rods_for_phi(0.4, 10, L * L * L);
  expect_matches_brute_force(random_rods(n, 10.0, {L, L, L}, {true, true, true}, 3), 0.4, "l=10");
}

TEST(NeighborList, MatchesBruteForceL40) {
  // l = 40, box 3l = 120 wide, phi = 0.1 -> N ~ 5410.
  const double L = 120;
  const int n = rods_for_phi(0.1, 40, L * L * L);
  expect_matches_brute_force(random_rods(n, 40.0, {L, L, L}, {true, true, true}, 4), 0.4, "l=40");
}

TEST(NeighborList, MatchesBruteForceOtherSkinsAndSegmentLengths) {
  const double L = 30;
  const int n = rods_for_phi(0.3, 10, L * L * L);
  const State st = random_rods(n, 10.0, {L, L, L}, {true, true, true}, 5);
  expect_matches_brute_force(st, 0.0, "l=10 skin=0");
  expect_matches_brute_force(st, 1.5, "l=10 skin=1.5");
  expect_matches_brute_force(st, 0.4, "l=10 seg_len=0.5", 0.5);
  expect_matches_brute_force(st, 0.4, "l=10 seg_len=3.7", 3.7);
  expect_matches_brute_force(st, 0.4, "l=10 seg_len=100 (n_sub=1)", 100.0);
}

TEST(NeighborList, MatchesBruteForceOpenAxisAndRodsOutsideBox) {
  // z open: rods spread over [-25, 55] around a nominal [0, 30]; x, y periodic with centres up
  // to 0.7 outside the box (the engine wraps, but the list must tolerate slight excursions).
  const double L = 30;
  const int n = rods_for_phi(0.3, 10, L * L * L);
  State st = random_rods(n, 10.0, {L, L, L}, {true, true, false}, 6, {0.7, 0.7, 25});
  expect_matches_brute_force(st, 0.4, "l=10 z open");
  // l = 40 with one open axis and a nominal box that is much smaller than the rod cloud.
  State st40 = random_rods(3000, 40.0, {120, 120, 10}, {true, true, false}, 7, {0.5, 0.5, 60});
  expect_matches_brute_force(st40, 0.4, "l=40 z open");
  // All axes open, a few rods far away (grid must stay small).
  State so = random_rods(800, 10.0, {30, 30, 30}, {false, false, false}, 8);
  so.pos[0] = {1e5, -3e4, 2e5};
  so.pos[1] = {-1e5, 3e4, -2e5};
  expect_matches_brute_force(so, 0.4, "all open, far outliers");
}

TEST(NeighborList, MatchesBruteForceFewPeriodicCells) {
  // Periodic axes with only 2 cells: spheres in L = 2.9 (cell >= d + skin = 1.4), l = 1 in L = 5
  // (n_sub = 1, cell >= d + skin + l = 2.4), l = 10 with one sub-segment in a box just above the
  // minimum 2 (l + d + skin) = 22.8, and slabs with one thin periodic axis.
  expect_matches_brute_force(random_rods(60, 0.0, {2.9, 2.9, 2.9}, {true, true, true}, 9), 0.4, "l=0 L=2.9");
  expect_matches_brute_force(random_rods(150, 1.0, {5, 5, 5}, {true, true, true}, 10), 0.4, "l=1 L=5");
  expect_matches_brute_force(random_rods(300, 10.0, {23, 23, 23}, {true, true, true}, 11), 0.4,
                             "l=10 L=23 n_sub=1", 100.0);
  expect_matches_brute_force(random_rods(400, 10.0, {60, 23, 60}, {true, true, true}, 12), 0.4,
                             "l=10 slab Ly=23", 100.0);
  expect_matches_brute_force(random_rods(400, 10.0, {23, 40, 23}, {true, true, false}, 13), 0.4,
                             "l=10 Lx=23 z open", 100.0);
  // Boxes just above the minimum with several sub-segments: the cells around one rod wrap around
  // the periodic axis (5 cells of 4.6 by default, 3 cells of 7.6 with seg_len = 5), so the same
  // cell is reachable with two image shifts.
  expect_matches_brute_force(random_rods(600, 10.0, {22.9, 22.9, 22.9}, {true, true, true}, 26), 0.4,
                             "l=10 L=22.9");
  expect_matches_brute_force(random_rods(600, 10.0, {22.9, 22.9, 22.9}, {true, true, true}, 27), 0.4,
                             "l=10 L=22.9 seg_len=5", 5.0);
  expect_matches_brute_force(random_rods(600, 40.0, {83, 83, 83}, {true, true, true}, 28), 0.4, "l=40 L=83");
}

// Pairs placed exactly at d + skin -+ 1e-6, the tightest case for the broad-phase bound: rod B's
// tip sits at distance delta from an interior point p of rod A along a normal n of A, and B points
// into the half-space dot(x - p, n) >= delta, so the backbone distance is exactly delta. Includes
// side-by-side parallel pairs, end-on pairs and pairs straddling the periodic faces.
TEST(NeighborList, CraftedPairsAtTheCutoff) {
  for (const double l : {0.0, 10.0, 40.0}) {
    const double skin = 0.4, rc = 1.0 + skin, h = 0.5 * l;
    const double L = l > 0 ? 3 * l : 12.0;
    State st = random_rods(0, l, {L, L, L}, {true, true, l != 10.0}, 0);
    std::mt19937_64 rng(31 + static_cast<int>(l));
    std::uniform_real_distribution<double> U(0.0, 1.0);
    std::vector<std::pair<std::int32_t, std::int32_t>> inside;
    for (int q = 0; q < 400; ++q) {
      const Vec3 ua = random_unit(rng);
      const Vec3 ca{U(rng) * L, U(rng) * L, U(rng) * L};
      const Vec3 n = unit(cross(ua, random_unit(rng)));
      const double delta = rc + (q % 2 == 0 ? -1e-6 : 1e-6);
      const Vec3 p = ca + (2 * U(rng) - 1) * 0.999 * h * ua;
      Vec3 w;  // B's direction from its tip, dot(w, n) >= 0
      switch (q % 8) {
        case 0:
          w = ua;
          break;  // parallel, side by side
        case 2:
          w = n;
          break;  // end-on
        default:
          w = random_unit(rng);
          if (dot(w, n) < 0) w = -w;
      }
      const Vec3 cb = p + delta * n + h * w;
      Vec3 pa = ca, pb = cb;  // wrap like the engine does (z open for l = 10: leave it)
      for (int k = 0; k < 3; ++k) {
        if (!st.box.periodic[k]) continue;
        pa[k] -= L * std::floor(pa[k] / L);
        pb[k] -= L * std::floor(pb[k] / L);
      }
      const auto ia = static_cast<std::int32_t>(st.size());
      st.add_rod(ia, pa, quat_from_axis(ua));
      st.add_rod(ia + 1, pb, quat_from_axis(w));
      if (delta < rc) inside.emplace_back(ia, ia + 1);
    }
    // The full broad phase at the cutoff itself (margin 0), the default, and a broad phase at
    // a larger cutoff whose own bound then sits exactly at these pairs (skin 0.4 - 0.3, margin 0.3).
    const PairList ref = brute_force_pairs(st, rc);
    for (const auto& [sk, margin] :
         {std::pair{skin, 0.0}, std::pair{skin, -1.0}, std::pair{skin - 0.3, 0.3}}) {
      NeighborList nl(sk);
      nl.set_outer_margin(margin);
      nl.build(st);
      if (sk != skin) {
        // The outer list holds the pairs within (1 + 0.1) + 0.3 = rc; the list itself those within 1.1.
        EXPECT_EQ(nl.stats().outer_margin, 0.3) << "l=" << l;
        EXPECT_TRUE(nl.pairs() == brute_force_pairs(st, 1.0 + sk)) << "l=" << l;
        continue;
      }
      EXPECT_TRUE(nl.pairs() == ref) << "l=" << l << " margin " << margin;
      const std::set<std::pair<std::int32_t, std::int32_t>> listed(nl.pairs().begin(), nl.pairs().end());
      for (const auto& pr : inside) EXPECT_EQ(listed.count(pr), 1u) << "l=" << l << " pair " << pr.first;
      for (std::int32_t a = 1; a < static_cast<std::int32_t>(st.size()); a += 4)  // odd q: just outside
        EXPECT_EQ(listed.count({a + 1, a + 2}), 0u) << "l=" << l << " pair " << a + 1;
    }
  }
}

// One list object reused for systems of different size and shape (scratch buffers are reused).
TEST(NeighborList, ReusedAcrossDifferentSystems) {
  NeighborList nl(0.4);
  const State a = random_rods(1500, 40.0, {120, 120, 120}, {true, true, true}, 41);
  const State b = random_rods(500, 0.0, {10, 10, 10}, {true, false, true}, 42);
  const State c = random_rods(700, 10.0, {30, 30, 30}, {true, true, true}, 43);
  for (const State* s : {&a, &b, &c, &a}) {
    nl.build(*s);
    EXPECT_TRUE(nl.pairs() == brute_force_pairs(*s, 1.4));
  }
  EXPECT_EQ(nl.stats().builds, 4);
}

TEST(NeighborList, EmptyAndSingleRod) {
  State st = random_rods(0, 10.0, {30, 30, 30}, {true, true, true}, 14);
  NeighborList nl;
  nl.build(st);
  EXPECT_TRUE(nl.pairs().empty());
  st = random_rods(1, 10.0, {30, 30, 30}, {true, true, false}, 15);
  nl.build(st);
  EXPECT_TRUE(nl.pairs().empty());
  EXPECT_FALSE(nl.needs_rebuild(st));
}

// The brute-force oracle itself, against an independent segment distance: the pair sets agree
// except for pairs whose distance is within 1e-9 of the cutoff (rounding).
TEST(NeighborList, OracleAgreesWithIndependentDistance) {
  const double L = 30, cut = 1.4;
  const State st = random_rods(rods_for_phi(0.3, 10, L * L * L), 10.0, {L, L, L}, {true, true, true}, 16);
  const PairList bf = brute_force_pairs(st, cut);
  const std::set<std::pair<std::int32_t, std::int32_t>> got(bf.begin(), bf.end());
  const double h = 5.0;
  std::size_t n_ref = 0;
  for (std::int32_t i = 0; i < static_cast<std::int32_t>(st.size()); ++i) {
    for (std::int32_t j = i + 1; j < static_cast<std::int32_t>(st.size()); ++j) {
      const Vec3 dr = st.box.minimum_image(st.pos[j] - st.pos[i]);
      const double dist =
          std::sqrt(ref_segment_dist2(st.pos[i], st.axis(i), h, st.pos[i] + dr, st.axis(j), h));
      if (std::abs(dist - cut) < 1e-9) continue;
      const bool in = dist < cut;
      n_ref += in;
      EXPECT_EQ(in, got.count({i, j}) == 1) << i << " " << j << " dist " << dist;
    }
  }
  EXPECT_NEAR(static_cast<double>(n_ref), static_cast<double>(bf.size()), 2.0);
  EXPECT_GT(n_ref, st.size());  // dense enough to be a real test
}

TEST(NeighborList, DeterministicAcrossThreadCounts) {
  const double L = 120;
  const State st = random_rods(rods_for_phi(0.1, 40, L * L * L), 40.0, {L, L, L}, {true, true, true}, 17);
  const int saved = omp_get_max_threads();
  for (const double margin : {0.0, -1.0}) {
    NeighborList a, b;
    a.set_outer_margin(margin);
    b.set_outer_margin(margin);
    omp_set_num_threads(1);
    a.build(st);
    omp_set_num_threads(4);
    b.build(st);
    omp_set_num_threads(saved);
    EXPECT_TRUE(a.pairs() == b.pairs());
    EXPECT_TRUE(a.pair_dist2() == b.pair_dist2());
    EXPECT_TRUE(a.order() == b.order());
    EXPECT_EQ(a.stats().candidates, b.stats().candidates);
  }
}

// ---------------------------------------------------------------------------------------------
// Rebuild criterion: largest tip displacement max(|dr + (l/2) du|, |dr - (l/2) du|) since the
// last build > skin/2.

TEST(NeighborList, NeedsRebuildTranslation) {
  const double skin = 0.4;
  State st = random_rods(200, 10.0, {30, 30, 30}, {true, true, true}, 18);
  NeighborList nl(skin);
  EXPECT_TRUE(nl.needs_rebuild(st));  // never built
  EXPECT_TRUE(nl.update(st));
  EXPECT_FALSE(nl.needs_rebuild(st));
  EXPECT_FALSE(nl.update(st));
  const Vec3 p0 = st.pos[7];
  st.pos[7] = p0 + Vec3{0.19 / std::sqrt(3.0), 0.19 / std::sqrt(3.0), -0.19 / std::sqrt(3.0)};  // 0.19 < 0.2
  EXPECT_FALSE(nl.needs_rebuild(st));
  st.pos[7] = p0 + Vec3{0.0, 0.21, 0.0};  // 0.21 > 0.2
  EXPECT_TRUE(nl.needs_rebuild(st));
  st.pos[7] = p0;
  EXPECT_FALSE(nl.needs_rebuild(st));
  // Crossing a periodic face: the wrapped position jumps by L but the rod moved by 0.1 only.
  st.pos[3] = {29.95, 10, 10};
  nl.build(st);
  st.pos[3] = {0.05, 10, 10};
  EXPECT_FALSE(nl.needs_rebuild(st));
  st.pos[3] = {0.25, 10, 10};  // moved 0.3
  EXPECT_TRUE(nl.needs_rebuild(st));
  EXPECT_TRUE(nl.update(st));
  EXPECT_EQ(nl.stats().builds, 3);
}

TEST(NeighborList, NeedsRebuildRotation) {
  // l = 10, h = 5: rotating by theta moves the tips by h |du| = 2 h sin(theta/2).
  const double skin = 0.4, h = 5.0;
  State st = random_rods(100, 10.0, {30, 30, 30}, {true, true, true}, 19);
  NeighborList nl(skin);
  nl.build(st);
  const Quat q0 = st.quat[11];
  const Vec3 perp = unit(cross(st.axis(11), Vec3{0.3, 0.5, 0.8}));
  auto rotated_by_tip_shift = [&](double tip) {
    const double theta = 2.0 * std::asin(tip / (2.0 * h));
    return quat_from_rotation_vector(theta * perp) * q0;
  };
  st.quat[11] = rotated_by_tip_shift(0.19);
  EXPECT_FALSE(nl.needs_rebuild(st));
  st.quat[11] = rotated_by_tip_shift(0.21);
  EXPECT_TRUE(nl.needs_rebuild(st));
  // Spinning about the rod's own axis moves nothing.
  st.quat[11] = q0 * quat_from_rotation_vector({0, 0, 2.0});
  EXPECT_FALSE(nl.needs_rebuild(st));
  // Translation and rotation add up at a tip, |dx + h du|: along the tip's motion 0.12 + 0.12 >
  // 0.2; along the rotation axis (normal to it) sqrt(0.12^2 + 0.12^2) = 0.17 < 0.2, where the
  // looser bound |dx| + h |du| = 0.24 would have rebuilt.
  const Vec3 p0 = st.pos[11], u0 = st.axis(11);
  st.quat[11] = rotated_by_tip_shift(0.12);
  const Vec3 tip_dir = unit(st.axis(11) - u0);
  st.pos[11] = p0 + 0.12 * tip_dir;
  EXPECT_TRUE(nl.needs_rebuild(st));
  st.pos[11] = p0 + 0.12 * perp;
  EXPECT_FALSE(nl.needs_rebuild(st));
  st.pos[11] = p0 + 0.14 * perp + 0.03 * tip_dir;  // |(0.14, 0.15)| = 0.205 > 0.2
  EXPECT_TRUE(nl.needs_rebuild(st));
}

// backbone_displacement is the largest displacement of any backbone point: brute force over s.
TEST(NeighborList, BackboneDisplacementIsTheLargestPointDisplacement) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> U(-1.0, 1.0);
  for (int trial = 0; trial < 200; ++trial) {
    const double h = 10.0 * (U(rng) + 1.0);
    const Vec3 dx{0.1 * U(rng), 0.1 * U(rng), 0.1 * U(rng)};
    const Vec3 du{0.01 * U(rng), 0.01 * U(rng), 0.01 * U(rng)};
    double worst = 0;
    for (int m = 0; m <= 1000; ++m) worst = std::max(worst, norm(dx + (-h + 2.0 * h * m / 1000.0) * du));
    EXPECT_NEAR(backbone_displacement(dx, du, h), worst, 1e-15) << "trial " << trial;
    EXPECT_LE(backbone_displacement(dx, du, h), norm(dx) + h * norm(du) + 1e-15);
  }
  EXPECT_EQ(backbone_displacement({0.3, 0, 0}, {0, 0.1, 0}, 0.0), 0.3);  // a sphere: its centre
  EXPECT_TRUE(std::isnan(backbone_displacement({NAN, 0, 0}, {0, 0, 0}, 5.0)));
  EXPECT_TRUE(std::isnan(backbone_displacement({0, 0, 0}, {0, NAN, 0}, 5.0)));
}

TEST(NeighborList, NeedsRebuildBoxShapeAndCount) {
  State st = random_rods(100, 10.0, {30, 30, 30}, {true, true, true}, 20);
  NeighborList nl;
  nl.build(st);
  EXPECT_FALSE(nl.needs_rebuild(st));
  State s2 = st;
  s2.box.hi.z = 31;
  EXPECT_TRUE(nl.needs_rebuild(s2));
  s2 = st;
  s2.box.periodic[2] = false;
  EXPECT_TRUE(nl.needs_rebuild(s2));
  s2 = st;
  s2.add_rod(100, {1, 1, 1}, Quat{});
  EXPECT_TRUE(nl.needs_rebuild(s2));
  s2 = st;
  s2.shape.length = 11;
  EXPECT_TRUE(nl.needs_rebuild(s2));
  nl.invalidate();
  EXPECT_TRUE(nl.update(st));
}

// The Verlet guarantee itself: after random moves that keep every tip within skin/2 of its
// build-time position (no rebuild requested), every pair within contact distance d is listed.
TEST(NeighborList, ListStaysValidWithoutRebuild) {
  const double skin = 0.4, L = 30;
  State st = random_rods(rods_for_phi(0.4, 10, L * L * L), 10.0, {L, L, L}, {true, true, true}, 21);
  NeighborList nl(skin);
  nl.build(st);
  std::mt19937_64 rng(22);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (std::size_t i = 0; i < st.size(); ++i) {
    // Tip shift budget 0.199 split between translation and rotation.
    const double a = 0.199 * U(rng), b = 0.199 - a;
    st.pos[i] += a * random_unit(rng);
    const Vec3 perp = unit(cross(st.axis(i), random_unit(rng)));
    st.quat[i] = normalized(quat_from_rotation_vector(2.0 * std::asin(b / 10.0) * perp) * st.quat[i]);
  }
  ASSERT_FALSE(nl.needs_rebuild(st));
  const std::set<std::pair<std::int32_t, std::int32_t>> listed(nl.pairs().begin(), nl.pairs().end());
  const PairList contacts = brute_force_pairs(st, 1.0);
  EXPECT_GT(contacts.size(), st.size() / 2);
  for (const auto& p : contacts) EXPECT_EQ(listed.count(p), 1u) << p.first << " " << p.second;
}

// The outer list: later builds refilter the pairs within d + skin + margin of the last full build
// until a backbone has moved margin / 2. Over a random walk of the rods, each build must give
// exactly the brute-force list within d + skin and the same pairs and distances (bitwise) as a
// list without the outer one, while most builds skip the broad phase; a walk that exceeds
// margin / 2 must trigger a full build.
TEST(NeighborList, OuterListGivesTheSameListsAsFullBuilds) {
  const double skin = 0.4, L = 36, l = 10;
  State st = random_rods(rods_for_phi(0.3, l, L * L * L), l, {L, L, L}, {true, true, true}, 31);
  NeighborList outer(skin), plain(skin);
  plain.set_outer_margin(0.0);
  const double margin = NeighborList::outer_margin_for(l, 1.0, skin);
  ASSERT_DOUBLE_EQ(margin, 1.2);  // 3 skin for l >= 10 d
  std::mt19937_64 rng(32);
  // Each rod drifts along its own direction and turns about its own axis normal to it.
  std::vector<Vec3> dir(st.size()), perp(st.size());
  for (std::size_t i = 0; i < st.size(); ++i) {
    dir[i] = random_unit(rng);
    perp[i] = unit(cross(st.axis(i), random_unit(rng)));
  }
  for (int step = 0; step < 12; ++step) {
    outer.build(st);
    plain.build(st);
    SCOPED_TRACE(testing::Message() << "build " << step);
    EXPECT_EQ(outer.stats().outer_margin, margin);
    EXPECT_EQ(plain.stats().outer_margin, 0.0);
    ASSERT_TRUE(outer.pairs() == plain.pairs());
    ASSERT_TRUE(outer.pair_dist2() == plain.pair_dist2());  // the same exact distances, bit for bit
    EXPECT_TRUE(outer.pairs() == brute_force_pairs(st, 1.0 + skin));
    // Per build: 0.06 d along dir and 0.006 rad about perp (tips move 0.06-0.09 d).
    for (std::size_t i = 0; i < st.size(); ++i) {
      st.pos[i] += 0.06 * dir[i];
      st.quat[i] = normalized(quat_from_rotation_vector(0.006 * perp[i]) * st.quat[i]);
    }
  }
  // After k builds a backbone point has moved 0.06 k to 0.09 k, so the outer list (margin / 2 =
  // 0.6 d) serves the builds up to k = 6 and is rebuilt between k = 7 and k = 10; a third full
  // build would need k >= 14.
  EXPECT_EQ(outer.stats().builds, 12);
  EXPECT_EQ(outer.stats().grid_builds, 2);
  EXPECT_EQ(plain.stats().grid_builds, 12);
  // A jump of one rod beyond margin / 2 updates the outer list at once: re-queried alone when
  // the other rods are within margin / 4 of their reference, else by a full build.
  const std::int64_t before = outer.stats().grid_builds;
  outer.build(st);  // refilter (nothing moved)
  EXPECT_EQ(outer.stats().grid_builds, before);
  st.pos[0] += Vec3{0.61, 0, 0};
  outer.build(st);
  // After twelve builds of drift most rods are past margin / 4 from the last full build: a full one.
  EXPECT_EQ(outer.stats().grid_builds, before + 1);
  EXPECT_TRUE(outer.pairs() == brute_force_pairs(st, 1.0 + skin));
  const std::int64_t partial_before = outer.stats().partial_builds;
  st.pos[1] += Vec3{0, 0.61, 0};
  outer.build(st);  // rod 1 alone is far out now (the others were just re-centred or are at rest)
  EXPECT_EQ(outer.stats().partial_builds, partial_before + 1);
  EXPECT_EQ(outer.stats().requeried, 1);
  EXPECT_TRUE(outer.pairs() == brute_force_pairs(st, 1.0 + skin));
}

// Partial updates of the outer list: when a few rods move fast and the rest barely at all (the
// collapse of a column: one rod of 18432 past margin / 2 at each full build), the fast rods are
// re-queried at their new poses instead of a full broad phase. Each build must still give
// exactly the brute-force list within d + skin, and the pairs and distances (bitwise) of a list
// without the outer one, with no full build after the first.
TEST(NeighborList, OuterListPartialUpdatesGiveTheSameLists) {
  const double skin = 0.4, L = 36, l = 10;
  State st = random_rods(rods_for_phi(0.3, l, L * L * L), l, {L, L, L}, {true, true, true}, 41);
  NeighborList outer(skin), plain(skin);
  plain.set_outer_margin(0.0);
  std::mt19937_64 rng(42);
  const std::size_t n = st.size();
  std::vector<Vec3> dir(n), perp(n);
  std::vector<double> speed(n);
  for (std::size_t i = 0; i < n; ++i) {
    dir[i] = random_unit(rng);
    perp[i] = unit(cross(st.axis(i), random_unit(rng)));
    speed[i] = i % 23 == 0 ? 0.15 : 0.006;  // 1 rod in 23 fast: 0.15 d per build, the rest 0.006
  }
  std::int64_t requeried = 0;
  for (int step = 0; step < 30; ++step) {
    outer.build(st);
    plain.build(st);
    SCOPED_TRACE(testing::Message() << "build " << step);
    ASSERT_TRUE(outer.pairs() == plain.pairs());
    ASSERT_TRUE(outer.pair_dist2() == plain.pair_dist2());
    EXPECT_TRUE(outer.pairs() == brute_force_pairs(st, 1.0 + skin));
    requeried += outer.stats().requeried;
    // The refilters pass over pairs by their distance bounds (none at the full build), and the
    // list above is still exact.
    if (step > 0) {
      EXPECT_GT(outer.stats().bound_skipped, 0);
    }
    for (std::size_t i = 0; i < n; ++i) {
      st.pos[i] += speed[i] * dir[i];
      st.quat[i] = normalized(quat_from_rotation_vector(0.1 * speed[i] * perp[i]) * st.quat[i]);
    }
  }
  // A fast rod's tips move 0.15-0.225 d per build (its centre 0.15 d, its turn 0.015 rad times
  // l / 2 = 5 d): past margin / 2 = 0.6 d after 3-4 builds, when the rods past margin / 4 (the
  // fast ones) are re-queried. The slow ones move at most 0.009 d per build, 0.27 d < margin / 4
  // in all: never re-queried, so no full build is due, and the list depends on their reference
  // poses being kept apart from their current ones.
  EXPECT_EQ(outer.stats().grid_builds, 1);
  EXPECT_GE(outer.stats().partial_builds, 6);
  EXPECT_GT(requeried, 0);
  EXPECT_LE(requeried, outer.stats().partial_builds * static_cast<std::int64_t>(n / 23 + 1));
  // Every rod past margin / 4 and rod 0 past margin / 2 (0.35 + 0.3 d from any reference): more
  // than a quarter to re-query, so a full build instead.
  const std::int64_t full_before = outer.stats().grid_builds;
  for (std::size_t i = 0; i < n; ++i) st.pos[i] += 0.35 * dir[i];
  st.pos[0] += Vec3{0.3, 0, 0};
  outer.build(st);
  EXPECT_EQ(outer.stats().requeried, 0);
  EXPECT_EQ(outer.stats().grid_builds, full_before + 1);
  EXPECT_TRUE(outer.pairs() == brute_force_pairs(st, 1.0 + skin));
}

// A partial update that throws (here: a sub-segment length that needs more than 2^31 points)
// must not leave an outer list that the next build trusts: the re-queried rods' references
// have moved, their pairs not. The next build must be a full one and give the exact list.
TEST(NeighborList, ThrowInPartialUpdateForcesFullBuild) {
  const double skin = 0.4, L = 36, l = 10;
  State st = random_rods(rods_for_phi(0.3, l, L * L * L), l, {L, L, L}, {true, true, true}, 43);
  NeighborList nl(skin);
  nl.build(st);
  const std::int64_t full = nl.stats().grid_builds;
  st.pos[0] += Vec3{3.0, 0, 0};  // rod 0 alone far out: a partial update is due
  nl.set_segment_length(1e-5);   // 10^6 sub-segments per rod: the update throws
  EXPECT_THROW(nl.build(st), std::invalid_argument);
  nl.set_segment_length(0.0);
  nl.build(st);
  EXPECT_EQ(nl.stats().grid_builds, full + 1);
  EXPECT_TRUE(nl.pairs() == brute_force_pairs(st, 1.0 + skin));
}

// Spheres and short rods keep no outer list (it would hold 6.5x the pairs for spheres), and a
// box too small for the outer cutoff's minimum image falls back to none.
TEST(NeighborList, OuterMarginDefaultsAndSmallBoxes) {
  EXPECT_EQ(NeighborList::outer_margin_for(0.0, 1.0, 0.4), 0.0);
  EXPECT_EQ(NeighborList::outer_margin_for(5.0, 1.0, 0.4), 0.0);
  EXPECT_DOUBLE_EQ(NeighborList::outer_margin_for(40.0, 1.0, 0.4), 1.2);
  // l = 10 in a periodic box of 2 (l + d + skin) = 22.8 <= L < 2 (l + d + skin + 1.2) = 25.2.
  const double L = 24;
  const State st = random_rods(rods_for_phi(0.2, 10, L * L * L), 10.0, {L, L, L}, {true, true, true}, 33);
  NeighborList nl(0.4);
  nl.build(st);
  EXPECT_EQ(nl.stats().outer_margin, 0.0);
  EXPECT_TRUE(nl.pairs() == brute_force_pairs(st, 1.4));
}

// ---------------------------------------------------------------------------------------------
// Broad-phase quality: l = 40 at phi = 0.1 in a 3l box. A centre-based cell list would test
// ~ N (2 (l + d + skin))^3 / V candidates per rod (hundreds); the sub-segment grid must stay
// within 5x the real partners within d + skin (counts are partners per rod, 2 pairs / N).
TEST(NeighborList, CandidatesPerRodL40) {
  const double L = 120;
  const int n = rods_for_phi(0.1, 40, L * L * L);
  const State st = random_rods(n, 40.0, {L, L, L}, {true, true, true}, 23);
  NeighborList nl(0.4);
  nl.set_outer_margin(0.0);  // the broad phase at d + skin itself
  nl.build(st);
  const double cand = nl.stats().candidates_per_rod, real = nl.stats().pairs_per_rod;
  const double centre_cell = n * std::pow(2 * (40 + 1.4), 3) / (L * L * L);
  std::printf(
      "[l=40 phi=0.1] N=%d n_sub=%d: candidates/rod %.2f, pairs/rod %.2f, ratio %.2f "
      "(centre cell list would give ~%.0f)\n",
      n, nl.stats().n_sub, cand, real, cand / real, centre_cell);
  EXPECT_GT(real, 1.0);
  EXPECT_LT(cand, 5.0 * real);
  EXPECT_GE(cand, real);
}

// Cost: N = 20000 rods of l = 40 at phi = 0.1 on one thread. The requirement is well under a
// second on one core in a Release build; the assertion is looser (shared/sanitized machines).
TEST(NeighborList, BuildTimeN20000L40) {
  const int n = 20000;
  const double L = std::cbrt(n * RodShape::uniform(1, 40, 1).volume() / 0.1);
  const State st = random_rods(n, 40.0, {L, L, L}, {true, true, true}, 24);
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  NeighborList nl(0.4);
  nl.set_outer_margin(0.0);  // every build a full one (with the outer list they would refilter)
  nl.build(st);              // warm-up (page faults)
  double best = 1e30;
  for (int r = 0; r < 3; ++r) {
    nl.build(st);
    best = std::min(best, nl.stats().last_build_seconds);
  }
  omp_set_num_threads(saved);
  std::printf("[N=20000 l=40 phi=0.1 L=%.1f] build %.3f s on 1 thread, candidates/rod %.2f, pairs/rod %.2f\n",
              L, best, nl.stats().candidates_per_rod, nl.stats().pairs_per_rod);
  EXPECT_LT(best, 5.0);
}

// A periodic axis shorter than 2 (l + d + skin) breaks the minimum image.
TEST(NeighborList, RejectsBoxTooSmallForRods) {
  State st = random_rods(10, 40.0, {120, 50, 120}, {true, true, true}, 25);
  NeighborList nl(0.4);
  try {
    nl.build(st);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("axis y"), std::string::npos) << msg;
    EXPECT_NE(msg.find("50"), std::string::npos) << msg;
    EXPECT_NE(msg.find("82.8"), std::string::npos) << msg;  // 2 (40 + 1 + 0.4)
  }
  st.box.periodic[1] = false;  // the same length on an open axis is fine
  EXPECT_NO_THROW(nl.build(st));
  EXPECT_TRUE(nl.pairs() == brute_force_pairs(st, 1.4));
}
