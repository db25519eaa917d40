// Validation part 1b, short form for the CI tier: spheres settling onto a frictional floor,
// rodpile against LAMMPS (lammps_settle.hpp; docs/validation.md), for 600 tau instead of the long
// form's 1000 (val_lammps_settle_slow.cpp, scripts/test.sh --full).
#include "lammps_settle.hpp"

using namespace rodpile::validation;

// The long form's 360 spheres in a 6.6 x 6.6 box, 30 000 steps of dt = 0.02 (600 tau; the free
// fall of the top layer takes ~150 tau, and every sphere is slower than 2e-3 d/tau by 600 tau),
// four seeds per code. Reference: LAMMPS gran/hooke/history on the same starts. Tolerance as in
// the long form: the settled phi and bulk phi means agree within 3 combined sem + 0.002.
// (Half the spheres, 180, is not a shorter equivalent: there rodpile's top layer settles 0.18 d
// higher than LAMMPS's on every seed, phi 0.550 against 0.577, docs/validation.md.)
TEST(LammpsSettle, SpherePackingFractionMatchesShort) {
  SettleCase c;
  c.steps = 30000;
  compare_settling_with_lammps(c);
}
