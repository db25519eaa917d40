// Validation part 3c, short form for the CI tier: the time step of the paper's f(mu) scan at its
// corners (docs/timestep.md, "The scan's corners"): near-spheres (l = 0.1) and l = 20 and 40 rods
// at the scan's largest friction, mu = 1, where the tangential spring carries the most force. The
// long form (val_timestep_scan_slow.cpp, scripts/test.sh --full) compares whole reduced workflows
// at dt = 0.01 and 0.02; this form checks its premise: each encounter of two rods, and of a rod
// with the floor, against a 16x smaller reference step (encounters.hpp).
#include "encounters.hpp"

using namespace rodpile::validation;

// Reference: each encounter at dt = 0.01 / 16; the measure is the largest difference of a
// velocity or tip (surface) speed 6 tau after the start, in units of the approach speed. The
// contact of two near-spheres lasts t_c = pi sqrt(m_eff / k_n) = pi sqrt(1/2) = 2.2 tau, that of
// two rod tips about 1.1 tau (encounters.hpp). Near-spheres are resolved within 0.2 % at any mu.
// For long rods the error grows with mu, about linearly in dt (a stuck tip spring turns the rods;
// docs/timestep.md, "The scan's corners", has the table over l and mu): at mu = 1 it is 0.4 %
// (l = 20) and 0.9 % (l = 40) at dt = 0.01, 1.1 % and 1.9 % at dt = 0.02, against at most 0.4 %
// for l = 40 at mu = 0.1 (val_timestep_l40_short.cpp). Each bound below is the measured error
// with a margin of about a third, so that a change of the law's accuracy fails here.
TEST(TimeStep, NearSphereContactsAtMu1ConvergedAtTwiceTheDefaultDtShort) {
  check_encounters(0.1, {0.01, 0.02}, 0.01 / 16, 6.0, 0.003, 1.0);  // measured 0.19 %
}

TEST(TimeStep, L20TipContactsAtMu1WithinHalfAPercentAtTheDefaultDtShort) {
  check_encounters(20.0, {0.01}, 0.01 / 16, 6.0, 0.005, 1.0);  // measured 0.37 %
  check_encounters(20.0, {0.02}, 0.01 / 16, 6.0, 0.015, 1.0);  // measured 1.10 %
}

TEST(TimeStep, L40TipContactsAtMu1WithinAPercentAtTheDefaultDtShort) {
  check_encounters(40.0, {0.01}, 0.01 / 16, 6.0, 0.0125, 1.0);  // measured 0.94 %
  check_encounters(40.0, {0.02}, 0.01 / 16, 6.0, 0.025, 1.0);   // measured 1.89 %
}
