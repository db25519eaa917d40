// Validation part 3c: the time step of the paper's f(mu) scan (docs/timestep.md, "The scan's
// corners"). The scan (scripts/paper_campaign.py, group scan) runs examples/paper_a1/l40_mu0.1.toml
// with l = 0.1, 10, 20, 40 and mu from 0.02 to 1; the l = 40 columns are converged at dt = 0.02
// and 0.03 (val_timestep_l40_slow.cpp). This test covers the other corners of the scan: near-spheres
// (l = 0.1, phi0 = 0.55) at the lowest and highest friction (mu = 0.02, 1) and l = 20 rods
// (phi0 = 0.24) at mu = 0.1 (the column collapses) and 1 (it stands). Each is the scan's job at a
// reduced size, N = 1500 (l = 20: L_x = 46 d > 2 (l + d + skin), the prepare's smallest cube),
// prepared, settled for at most 1000 tau (l = 0.1; the fall from 12 d takes ~150 tau) or 1500 tau
// (l = 20; ~300 tau) and collapsed for 1000 tau, three seeds at the default dt = 0.01 and at
// 2 dt = 0.02. Each observable's mean must agree within 2 combined sem plus a floor
// (timestep_jobs.hpp). The CI tier runs the short form, val_timestep_scan_short.cpp.
#include <sstream>

#include "timestep_jobs.hpp"

using namespace rodpile::validation;

namespace {

constexpr int kN = 1500;

TimeStepJob scan_job(double length, double phi0, double mu, double settle) {
  std::ostringstream tag;
  tag << "scan_l" << length << "_mu" << mu;
  return {tag.str(),
          "examples/paper_a1/l40_mu0.1.toml",
          {"system.length=" + std::to_string(length), "system.phi0=" + std::to_string(phi0),
           "system.rods=" + std::to_string(kN), "contact.mu=" + std::to_string(mu),
           "settle.t_max=" + std::to_string(settle)},
          kN};
}

const std::vector<double> kDt = {0.01, 0.02};

}  // namespace

TEST(TimeStep, NearSpheresAtMu002ConvergedAtTwiceTheDefaultDt) {
  EXPECT_GT(compare_time_steps(scan_job(0.1, 0.55, 0.02, 1000), kDt, 1000), 0.1) << "the pile must flow";
}

TEST(TimeStep, NearSpheresAtMu1ConvergedAtTwiceTheDefaultDt) {
  EXPECT_GT(compare_time_steps(scan_job(0.1, 0.55, 1.0, 1000), kDt, 1000), 0.02) << "some rods must leave";
}

TEST(TimeStep, L20AtMu01ConvergedAtTwiceTheDefaultDt) {
  EXPECT_GT(compare_time_steps(scan_job(20, 0.24, 0.1, 1500), kDt, 1000), 0.1) << "the column must flow";
}

TEST(TimeStep, L20AtMu1ConvergedAtTwiceTheDefaultDt) {
  EXPECT_GT(compare_time_steps(scan_job(20, 0.24, 1.0, 1500), kDt, 1000), 0.005) << "some rods must leave";
}
