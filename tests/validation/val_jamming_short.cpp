// Validation part 2, short form for the CI tier: frictionless jamming of spherocylinders
// (Heussinger, PRE 102, 022903 (2020); jamming.hpp; docs/validation.md), l = 5 with a coarser
// bisection than the long form (val_jamming_slow.cpp, scripts/test.sh --full).
#include <gtest/gtest.h>

#include "jamming.hpp"

using namespace rodpile;
using namespace rodpile::validation;

// l = 5, N = 320 and the start phi = 0.46 of the long form (which measured
// phi_J = 0.536), but bisected to 2e-3 instead of 5e-4. Reference: the isostatic count z = 8 + 2 f0
// of the paper above, and phi_J of the long form. Tolerances as in the long form: phi_J in
// [0.50, 0.58]; z within 0.6 of 8 + 2 f0 and below 10; f0 > 0.5; fewer than 10 % rattlers; and
// phi_J within 0.01 of the long form's 0.5363.
TEST(Jamming, ShortRodsL5Short) {
  JamParams p;
  p.length = 5.0;
  p.n = 320;
  p.seed = 1;
  p.phi_start = 0.46;
  p.dphi_min = 2e-3;
  const JamResult r = find_jamming_and_report(p);
  EXPECT_GT(r.phi_lo, 0.50);
  EXPECT_LT(r.phi_hi, 0.58);
  // A regression guard besides the isostatic count, which alone let every mutation tried through
  // (docs/validation.md): the same seed and start jammed at 0.5363 in the long form's slower
  // bisection (here 0.5368); a backbone 20 % short jams at 0.575.
  EXPECT_NEAR(0.5 * (r.phi_lo + r.phi_hi), 0.5363, 0.01);
  EXPECT_GT(r.e_per_rod, p.e_jam);
  EXPECT_LT(r.n_rattlers, p.n / 10);
  EXPECT_GT(r.f0, 0.5);
  EXPECT_NEAR(r.z, 8.0 + 2.0 * r.f0, 0.6);
  EXPECT_LT(r.z, 10.0);
}
