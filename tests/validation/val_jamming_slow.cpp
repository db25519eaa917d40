// Validation part 2: frictionless jamming of spherocylinders (Heussinger, PRE 102, 022903 (2020)).
// Quasi-static compression with the FIRE minimiser (tests/validation/jamming.hpp) gives the jamming
// packing fraction phi_J and, from the first jammed state, the contact number z of the rods that
// bear load and the fraction f0 of them touched at both ends. Isostaticity of the paper's counting
// (4 degrees of freedom per rod, plus the axial translation for the f0 rods blocked at both ends)
// predicts z = 8 + 2 f0. Numbers measured: docs/validation.md.
#include <gtest/gtest.h>

#include "jamming.hpp"

using namespace rodpile;
using namespace rodpile::validation;

// l = 5, N = 320 (the smallest N whose periodic box at phi_J still satisfies L >= 2 (l + d + skin)).
// Measured: phi_J = 0.536, z = 9.31, f0 = 0.88, 8 + 2 f0 = 9.75: the packing is slightly
// hypostatic, as reported for moderate aspect ratios (docs/validation.md). Tolerances: phi_J in
// [0.50, 0.58]; z within 0.6 of 8 + 2 f0 and below 10 (= 2 x 5 dof, full isostaticity); f0 > 0.5.
TEST(Jamming, ShortRodsL5) {
  JamParams p;
  p.length = 5.0;
  p.n = 320;
  p.seed = 1;
  p.phi_start = 0.46;
  const JamResult r = find_jamming_and_report(p);
  EXPECT_GT(r.phi_lo, 0.50);
  EXPECT_LT(r.phi_hi, 0.58);
  EXPECT_GT(r.e_per_rod, p.e_jam);
  EXPECT_LT(r.n_rattlers, p.n / 10);
  EXPECT_GT(r.f0, 0.5);
  EXPECT_NEAR(r.z, 8.0 + 2.0 * r.f0, 0.6);
  EXPECT_LT(r.z, 10.0);
}

// l = 10, N = 700 (again the smallest N allowed by L >= 2 (l + d + skin) at phi_J). Measured:
// phi_J = 0.391, z = 8.82, f0 = 0.60, 8 + 2 f0 = 9.20. Note that the seed's phi0 = 0.41-0.42 for
// l = 10 lies ABOVE this phi_J (docs/validation.md discusses why). Tolerances: phi_J in
// [0.36, 0.44]; z within 0.6 of 8 + 2 f0; 0.3 < f0 < 0.9.
TEST(Jamming, LongRodsL10) {
  JamParams p;
  p.length = 10.0;
  p.n = 700;
  p.seed = 1;
  p.phi_start = 0.36;
  p.dphi_min = 1e-3;
  const JamResult r = find_jamming_and_report(p);
  EXPECT_GT(r.phi_lo, 0.36);
  EXPECT_LT(r.phi_hi, 0.44);
  EXPECT_GT(r.e_per_rod, p.e_jam);
  EXPECT_LT(r.n_rattlers, p.n / 10);
  EXPECT_GT(r.f0, 0.3);
  EXPECT_LT(r.f0, 0.9);
  EXPECT_NEAR(r.z, 8.0 + 2.0 * r.f0, 0.6);
}
