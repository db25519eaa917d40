// Validation part 1b in the CI tier: 360 spheres settling under gravity onto a frictional floor,
// rodpile against LAMMPS (lammps_settle.hpp; docs/validation.md). Until 2026-12-21 this was a
// slow test (145 s on a loaded VM); it now takes about 30 s, so it runs whole in the CI tier's
// Release pass (not under the sanitizers, where it would take minutes). 600 tau instead of 1000
// is not enough: two seeds then still have spheres faster than 2e-3 d/tau.
#include "lammps_settle.hpp"

using namespace rodpile::validation;

// 360 spheres in a 6.6 x 6.6 box, 50 000 steps of dt = 0.02 (1000 tau; the free fall of the top
// layer takes ~150 tau), four seeds per code. Reference: LAMMPS gran/hooke/history on the same
// starts. Tolerance: the settled phi and bulk phi means agree within 3 combined sem + 0.002, and
// every sphere is slower than 2e-3 d/tau at the end (measured: differences 0.13 sem and 0.7 sem,
// docs/validation.md).
TEST(LammpsSettle, SpherePackingFractionMatches) { compare_settling_with_lammps(SettleCase{}); }
