// Validation part 3b: the time step of the l = 40 columns (docs/timestep.md, "l = 40 at
// dt = 0.02"). The reduced fig2 job (examples/reduced/fig2_l40_mu0.1.toml at phi0 = 0.08: 2000
// rods of l = 40, a = 1, mu = 0.1: the column stands) and the reduced fig3 job
// (examples/reduced/fig3_l40_mu0.04.toml, the same at mu = 0.04: the column collapses) run the
// whole workflow (prepare, settle, collapse) through the stage runner at the default dt = 0.01
// and at 2 dt = 0.02 and 3 dt = 0.03, for three seeds. The settled packing fractions,
// f = N_out/N and the run-out after the collapse must change by less than their statistical
// error: then the paper's Figs. 2 and 3 may run at dt = 0.02 (the examples: half the steps) or
// 0.03. (At 0.04 the collapsing column's run-out grows by 4 d, 7 combined sem: docs/timestep.md.)
// The CI tier runs the short form, val_timestep_l40_short.cpp (scripts/test.sh --full runs this).
#include "timestep_jobs.hpp"

using namespace rodpile::validation;

namespace {

/// A shipped reduced job (2000 rods) at phi0 = 0.08, the density of docs/timestep.md's
/// measurements (made when the prepare of that time jammed at 0.1; the compress protocol no longer
/// does), settled for at most 1500 tau (the fall takes ~430 tau). The blow-up guard is that of the
/// full-size examples (their falls make transient overlaps beyond d/2).
TimeStepJob reduced(const std::string& job) {
  return {job,
          "examples/reduced/" + job,
          {"system.phi0=0.08", "settle.t_max=1500", "integration.max_overlap=0.99"},
          2000};
}

/// The default time step and the larger ones under test.
const std::vector<double> kDt = {0.01, 0.02, 0.03};

double compare_time_steps(const std::string& job, double collapse) {
  return rodpile::validation::compare_time_steps(reduced(job), kDt, collapse);
}

}  // namespace

// Fig. 2: the standing column, collapsed for 600 tau (f(t) levels off after ~500 tau).
TEST(TimeStep, PaperCaseL40ConvergedAtTwoAndThreeTimesTheDefaultDt) {
  EXPECT_GT(compare_time_steps("fig2_l40_mu0.1.toml", 600.0), 0.02)
      << "some rods must leave the box for f to test anything";
}

// Fig. 3: the column that collapses, for 1000 tau, so that the comparison covers the flow itself.
// With the inflate prepare of docs/results.md f passed 0.3 by then (0.375 at dt = 0.01); the
// compress prepare's columns, at the same phi0 = 0.08, flow less: f = 0.19 at t = 1000 (3 seeds,
// 2026-12-21, docs/validation.md section 5). f > 0.1 still means some 200 rods have flowed out.
TEST(TimeStep, CollapsingColumnL40Mu004ConvergedAtTwoAndThreeTimesTheDefaultDt) {
  EXPECT_GT(compare_time_steps("fig3_l40_mu0.04.toml", 1000.0), 0.1) << "the column must flow (f > 0.1)";
}
