// Validation part 3b, long form (scripts/test.sh --full): the time step of the l = 40 columns
// (timestep_l40.hpp; docs/timestep.md, "l = 40 at dt = 0.02"). The reduced fig2 job (2000 rods
// of l = 40, a = 1, mu = 0.1: the column stands) and the reduced fig3 job (the same at
// mu = 0.04: the column collapses) at dt = 0.01, 0.02 and 0.03, three seeds each: then the
// paper's Figs. 2 and 3 may run at dt = 0.02 (the examples: half the steps) or 0.03. (At 0.04 the
// collapsing column's run-out grows by 4 d, 7 combined sem: docs/timestep.md.) The CI tier runs
// the short form, val_timestep_l40_short.cpp.
#include "timestep_l40.hpp"

using namespace rodpile::validation;

// Fig. 2: the standing column, collapsed for 600 tau (f(t) levels off after ~500 tau).
// Reference: the runs at dt = 0.01. Tolerance: 2 combined sem + (1e-3 for phi, 20 rods for f,
// 1 d for the run-out).
TEST(TimeStep, PaperCaseL40ConvergedAtTwoAndThreeTimesTheDefaultDt) {
  L40Case c;
  c.job = "fig2_l40_mu0.1.toml";
  c.t_collapse = 600.0;
  EXPECT_GT(compare_l40_time_steps(c), 0.02) << "some rods must leave the box for f to test anything";
}

// Fig. 3: the column that collapses, for 1000 tau (f passes 0.3 by then and still rises slowly,
// docs/results.md), so that the comparison covers the flow itself. Reference and tolerance as
// above.
TEST(TimeStep, CollapsingColumnL40Mu004ConvergedAtTwoAndThreeTimesTheDefaultDt) {
  L40Case c;
  c.job = "fig3_l40_mu0.04.toml";
  c.t_collapse = 1000.0;
  EXPECT_GT(compare_l40_time_steps(c), 0.25) << "the column must collapse (f > 0.25)";
}
