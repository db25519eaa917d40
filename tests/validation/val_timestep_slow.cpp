// Validation part 3, long form (scripts/test.sh --full): time-step convergence of a settle and a
// collapse (timestep_settle.hpp; docs/timestep.md). The CI tier runs the short form,
// val_timestep_short.cpp.
#include "timestep_settle.hpp"

using namespace rodpile::validation;

// 300 rods of l = 5 in a 13 x 13 box, settled for 800 tau and collapsed for 400 tau at the
// default dt = 0.01 and at dt/2, three seeds. Reference: the same runs at dt/2. Tolerance: 2
// combined sem + 1e-3 for phi and phi_bulk, 2 combined sem + 3/N for f.
TEST(TimeStep, SettledPackingAndCollapseConvergedAtDefaultDt) { compare_time_steps(TimeStepCase{}); }
