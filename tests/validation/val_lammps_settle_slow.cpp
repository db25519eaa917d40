// Validation part 1b, long form (scripts/test.sh --full): 360 spheres settling under gravity onto a
// frictional floor, rodpile against LAMMPS (lammps_settle.hpp; docs/validation.md). The CI tier
// runs the short form, val_lammps_settle_short.cpp.
#include "lammps_settle.hpp"

using namespace rodpile::validation;

// 360 spheres in a 6.6 x 6.6 box, 50 000 steps of dt = 0.02 (1000 tau; the free fall of the top
// layer takes ~150 tau), four seeds per code. Reference: LAMMPS gran/hooke/history on the same
// starts. Tolerance: the settled phi and bulk phi means agree within 3 combined sem + 0.002
// (measured: differences 0.13 sem and 0.7 sem, docs/validation.md).
TEST(LammpsSettle, SpherePackingFractionMatches) { compare_settling_with_lammps(SettleCase{}); }
