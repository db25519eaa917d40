// Validation part 3, short form for the CI tier: time-step convergence at the default
// dt = 0.01 (docs/timestep.md). The long form (val_timestep_slow.cpp, scripts/test.sh --full)
// compares the settled packing and the collapse of 300 rods of l = 5 over three seeds, a
// statistical test that needs minutes; a smaller one does not settle in time or cannot resolve
// the change (150 rods, 700 tau: the phi change at dt/2 came out at 2 sem). This form checks the
// same claim where it is deterministic: l = 5 rods meeting each other and the floor near their
// tips (encounters.hpp), the contacts that limit the time step.
#include "encounters.hpp"

using namespace rodpile::validation;

// Reference: each encounter at dt = 0.01 / 16. Tolerance: at dt = 0.01 and dt/2 every velocity
// and tip speed 6 tau after the start within 0.2 % of the approach speed of the reference's.
// Measured (docs/validation.md): at most 0.084 % at dt = 0.01 (first order: half that at dt/2);
// 0.24-0.26 % on the floor at dt = 0.02 and 0.04, up to 0.43 % at 0.08.
TEST(TimeStep, TipContactsConvergedAtDefaultDtShort) {
  check_encounters(5.0, {0.01, 0.005}, 0.01 / 16, 6.0, 0.002);
}
