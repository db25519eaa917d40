// Validation part 3b, short form for the CI tier: the time step of the l = 40 columns
// (docs/timestep.md, "l = 40 at dt = 0.02"). The long form (val_timestep_l40_slow.cpp,
// scripts/test.sh --full) compares whole workflows; a reduced column cannot be made smaller than
// about 1450 rods (the prepare's periodic cube needs L >= 2 (l + d + skin) = 82.8), a minute per
// run. So this form checks the premise of the long form's result instead: the contacts that
// limit the time step of l = 40 rods, near their tips (encounters.hpp), are resolved at the
// steps the examples use (0.02) and the long form allows (0.03).
#include "encounters.hpp"

using namespace rodpile::validation;

// Reference: each encounter at dt = 0.01 / 16. Tolerance: at dt = 0.01, 0.02 and 0.03 every
// velocity and tip speed 6 tau after the start (the contact begins at t ~ 0.25 and lasts ~1.1 tau)
// within 1 % of the approach speed of the reference's. Measured (docs/validation.md): at most
// 0.4 % at these steps; 1.1-2.5 % at dt = 0.08, 2.4-3.2 % at 0.12.
TEST(TimeStep, StiffestL40ContactsConvergedAtTwoAndThreeTimesTheDefaultDtShort) {
  check_encounters(40.0, {0.01, 0.02, 0.03}, 0.01 / 16, 6.0, 0.01);
}
