// Sweeps: expansion (product / points / ranges), stable unique ids, validation before any run,
// the mu_c interpolation and its uncertainty on synthetic f(mu), no-crossing flags, aggregation
// of hand-written summary.json files, the sweep directory and the cluster exports.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "config/config.hpp"
#include "sweep/aggregate.hpp"
#include "sweep/executor.hpp"
#include "sweep/sweep_spec.hpp"
#include "test_helpers.hpp"

using namespace rodpile;
using namespace rodpile::sweep;
namespace fs = std::filesystem;
using nlohmann::json;
using rodpile::testing::slurp;

namespace {

const char* kBase = R"(
[base.system]
rods = 150
length = 2.0
aspect = 1.0
phi0 = 0.2
[base.settle]
t_max = 100.0
)";

SweepSpec parse(const std::string& body) {
  return parse_sweep_string(std::string(kBase) + body, "<string>", ".");
}

std::vector<std::string> ids(const SweepSpec& s) {
  std::vector<std::string> v;
  for (const auto& p : s.points) v.push_back(p.id);
  return v;
}

/// The ConfigError text of parsing `body`, or "" if it parses.
std::string error_of(const std::string& body) {
  try {
    parse(body);
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string fresh_dir(const std::string& name) {
  const std::string d = (fs::temp_directory_path() / ("rodpile_test_sweep_" + name)).string();
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

FMuRow row(double mu, double f, double sem, std::size_t n) {
  FMuRow r;
  r.l = 10;
  r.mu = mu;
  r.f.mean = f;
  r.f.sem = sem;
  r.f.n = n;
  return r;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Expansion

TEST(SweepSpec, ProductExpandsEveryCombinationWithTheBase) {
  const SweepSpec s = parse(R"(
[sweep]
mode = "product"
[sweep.vary]
"contact.mu" = [0.02, 0.04]
"run.seed" = {start = 1, count = 3}
)");
  EXPECT_EQ(s.mode, "product");
  ASSERT_EQ(s.points.size(), 6u);
  EXPECT_EQ(ids(s), (std::vector<std::string>{"mu0.02_seed1", "mu0.02_seed2", "mu0.02_seed3", "mu0.04_seed1",
                                              "mu0.04_seed2", "mu0.04_seed3"}));
  EXPECT_EQ(s.keys, (std::vector<std::string>{"contact.mu", "run.seed"}));
  const Point& p = s.points[4];
  EXPECT_DOUBLE_EQ(p.config.contact.mu, 0.04);
  EXPECT_EQ(p.config.run.seed, 2u);
  EXPECT_EQ(p.config.system.rods, 150);  // from the inline [base]
  EXPECT_DOUBLE_EQ(p.config.settle.t_max, 100.0);
  EXPECT_EQ(p.config.run.name, p.id);  // run.name follows the id
  // The stored TOML reads back to the same config.
  EXPECT_EQ(parse_config_string(p.config_toml), p.config);
}

TEST(SweepSpec, PointsModeCrossesEachPointWithVary) {
  // Table 1 style: phi0 depends on l, so (l, phi0) pairs are points; mu is crossed with them.
  const SweepSpec s = parse(R"(
[sweep]
mode = "points"
[[sweep.points]]
"system.length" = 2
"system.phi0" = 0.2
[[sweep.points]]
system.length = 3       # unquoted dotted keys work too
system.phi0 = 0.15
[sweep.vary]
"contact.mu" = [0.1, 0.4]
)");
  EXPECT_EQ(ids(s), (std::vector<std::string>{"l2_mu0.1_phi0.2", "l2_mu0.4_phi0.2", "l3_mu0.1_phi0.15",
                                              "l3_mu0.4_phi0.15"}));
  EXPECT_DOUBLE_EQ(s.points[2].config.system.length, 3.0);
  EXPECT_NEAR(*s.points[2].config.system.phi0, 0.15, 1e-12);
  EXPECT_DOUBLE_EQ(s.points[3].config.contact.mu, 0.4);
}

TEST(SweepSpec, Ranges) {
  std::vector<std::string> errors;
  Range log;
  log.start = 0.01;
  log.stop = 1;
  log.num = 5;
  log.scale = "log";
  const auto v = range_values("contact.mu", log, errors);
  ASSERT_TRUE(errors.empty());
  std::vector<std::string> ids_log;
  for (const auto& x : v) ids_log.push_back(x.id);
  EXPECT_EQ(ids_log, (std::vector<std::string>{"0.01", "0.03162", "0.1", "0.3162", "1"}));

  Range step;  // {start = 0.1, stop = 0.5, step = 0.1}: 0.3 comes out as 0.3, stop included
  step.start = 0.1;
  step.stop = 0.5;
  step.step = 0.1;
  std::vector<std::string> got;
  for (const auto& x : range_values("system.phi0", step, errors)) got.push_back(x.toml);
  EXPECT_EQ(got, (std::vector<std::string>{"0.1", "0.2", "0.3", "0.4", "0.5"}));

  Range ints;
  ints.start = 3;
  ints.count = 2;
  ints.integer = true;
  got.clear();
  for (const auto& x : range_values("run.seed", ints, errors)) got.push_back(x.toml);
  EXPECT_EQ(got, (std::vector<std::string>{"3", "4"}));
  EXPECT_TRUE(errors.empty());

  Range bad;
  bad.start = -1;
  bad.stop = 1;
  bad.num = 3;
  bad.scale = "log";
  EXPECT_TRUE(range_values("contact.mu", bad, errors).empty());
  ASSERT_EQ(errors.size(), 1u);
  EXPECT_NE(errors[0].find("contact.mu"), std::string::npos);

  // The same through the file: a geometric mu range as an inline table.
  const SweepSpec s = parse(R"(
[sweep.vary]
"contact.mu" = {start = 0.01, stop = 1, num = 3, scale = "log"}
)");
  EXPECT_EQ(ids(s), (std::vector<std::string>{"mu0.01", "mu0.1", "mu1"}));
}

// ---------------------------------------------------------------------------------------------
// Ids

TEST(SweepIds, ReadableCanonicalOrder) {
  const std::vector<Param> p{{"run.seed", value_int(1)},
                             {"system.phi0", value_double(0.42)},
                             {"contact.mu", value_double(0.04)},
                             {"system.length", value_int(10)}};
  EXPECT_EQ(point_id(p), "l10_mu0.04_phi0.42_seed1");
  EXPECT_EQ(point_id({{"floor.ct", value_double(1.5)}, {"dynamics.t_max", value_double(2e4)}}),
            "dynamics-tmax20000_floor-ct1.5");
  EXPECT_EQ(point_id({{"collapse.t_max", value_double(2e4)}}), "tcol20000");
  EXPECT_EQ(point_id({{"gravity.g", value_double(1e-3)}}), "g0.001");
  EXPECT_EQ(point_id({{"gravity.g", value_double(1e21)}}), "g1e21");  // '+' is dropped
  EXPECT_EQ(point_id({{"run.stages", value_string("prepare settle")}}), "run-stagesprepare-settle");
  EXPECT_EQ(point_id({}), "base");
}

TEST(SweepIds, StableUnderReorderingAndUnique) {
  const SweepSpec a = parse(R"(
[sweep.vary]
"system.length" = [2, 3]
"contact.mu" = [0.05, 0.5]
"run.seed" = [1, 2]
)");
  const SweepSpec b = parse(R"(
[sweep.vary]
"run.seed" = [2, 1]
"contact.mu" = [0.5, 0.05]
"system.length" = [3, 2]
)");
  std::vector<std::string> ia = ids(a), ib = ids(b);
  std::sort(ia.begin(), ia.end());
  std::sort(ib.begin(), ib.end());
  EXPECT_EQ(ia, ib);
  EXPECT_EQ(std::set<std::string>(ia.begin(), ia.end()).size(), 8u);
  EXPECT_EQ(ids(a), ids(parse(R"(
[sweep.vary]
"system.length" = [2, 3]
"contact.mu" = [0.05, 0.5]
"run.seed" = [1, 2]
)")));
}

// ---------------------------------------------------------------------------------------------
// Validation

TEST(SweepValidation, UnknownVaryKeyIsNamed) {
  const std::string e = error_of(R"(
[sweep.vary]
"contact.mux" = [0.1]
)");
  EXPECT_NE(e.find("unknown key 'contact.mux'"), std::string::npos) << e;
  EXPECT_NE(e.find("did you mean 'contact.mu'"), std::string::npos) << e;
}

TEST(SweepValidation, OutOfRangeCombinationNamesItsPoint) {
  // l = 40 does not fit the N = 150 box (lx >= 2 (l + d + skin)); l = 2 does.
  const std::string e = error_of(R"(
[sweep.vary]
"system.length" = [2, 40]
"contact.mu" = [0.1, -0.5]
)");
  EXPECT_NE(e.find("point l40_mu0.1"), std::string::npos) << e;
  EXPECT_NE(e.find("system.length = 40"), std::string::npos) << e;
  EXPECT_NE(e.find("too small"), std::string::npos) << e;
  EXPECT_NE(e.find("point l2_mu-0.5"), std::string::npos) << e;
  EXPECT_NE(e.find("contact.mu = -0.5"), std::string::npos) << e;
  EXPECT_EQ(e.find("point l2_mu0.1 "), std::string::npos) << e;  // the valid point is not blamed
}

TEST(SweepValidation, StructuralErrors) {
  EXPECT_NE(error_of("[sweep.vary]\n\"contact.mu\" = []\n").find("empty list"), std::string::npos);
  EXPECT_NE(error_of("[sweep.vary]\n\"contact.mu\" = [0.1, 0.1]\n").find("listed twice"), std::string::npos);
  EXPECT_NE(error_of("[sweep]\nmode = \"grid\"\n[sweep.vary]\n\"contact.mu\" = [0.1]\n").find("sweep.mode"),
            std::string::npos);
  EXPECT_NE(error_of("[sweep]\nmode = \"points\"\n[sweep.vary]\n\"contact.mu\" = [0.1]\n")
                .find("needs [[sweep.points]]"),
            std::string::npos);
  EXPECT_NE(
      error_of("[sweep.vary]\n\"contact.mu\" = [0.1]\n[execution]\njobz = 2\n").find("unknown key 'jobz'"),
      std::string::npos);
  EXPECT_NE(error_of("[sweep.vary]\n\"contact.mu\" = [0.1]\n[execution]\nthreshold = 2\n").find("threshold"),
            std::string::npos);
  EXPECT_NE(error_of("[sweep.vary]\n\"contact.mu\" = {start = 0.1}\n").find("range for contact.mu"),
            std::string::npos);
  EXPECT_NE(error_of(R"(
[sweep]
mode = "points"
[[sweep.points]]
"contact.mu" = 0.1
[sweep.vary]
"contact.mu" = [0.2]
)")
                .find("both in [[sweep.points]] and in [sweep.vary]"),
            std::string::npos);
  EXPECT_NE(error_of(R"(
[sweep]
mode = "points"
[[sweep.points]]
"contact.mu" = 0.1
[[sweep.points]]
"contact.mu" = 0.1
)")
                .find("listed twice"),
            std::string::npos);
  // An error of the base itself is reported once for all points.
  const std::string e = error_of("[base.contact]\ncn = -1\n[sweep.vary]\n\"contact.mu\" = [0.1, 0.2]\n");
  EXPECT_NE(e.find("all 2 points"), std::string::npos) << e;
  try {
    parse_sweep_string("[sweep.vary]\n\"contact.mu\" = [0.1]\n", "s.toml", ".");
    ADD_FAILURE() << "missing base accepted";
  } catch (const ConfigError& err) {
    EXPECT_NE(std::string(err.what()).find("missing base"), std::string::npos);
  }
}

TEST(SweepSpec, BaseFileRelativeToSweepFile) {
  const std::string d = fresh_dir("basefile");
  fs::create_directories(d + "/sub");
  std::ofstream(d + "/sub/base.toml") << "[system]\nrods = 150\nlength = 2.0\naspect = 1.0\nphi0 = 0.2\n";
  std::ofstream(d + "/sub/s.toml") << "base = \"base.toml\"\n[sweep.vary]\n\"contact.mu\" = [0.3]\n"
                                      "[execution]\njobs = 3\nthreads_per_job = 2\nout = \"x/y\"\n";
  const SweepSpec s = parse_sweep_file(d + "/sub/s.toml");
  ASSERT_EQ(s.points.size(), 1u);
  EXPECT_EQ(s.points[0].config.system.rods, 150);
  EXPECT_EQ(s.name, "s");
  EXPECT_EQ(s.exec.jobs, 3);
  EXPECT_EQ(s.exec.threads_per_job, 2);
  EXPECT_EQ(s.exec.out, "x/y");
}

TEST(SweepSpec, Parallelism) {
  EXPECT_EQ(resolve_parallelism(0, 0, 16, 100), (std::pair<int, int>{16, 1}));  // many small runs
  EXPECT_EQ(resolve_parallelism(0, 0, 16, 2), (std::pair<int, int>{2, 8}));     // few runs: threads
  EXPECT_EQ(resolve_parallelism(4, 0, 16, 100), (std::pair<int, int>{4, 4}));
  EXPECT_EQ(resolve_parallelism(0, 4, 16, 100), (std::pair<int, int>{4, 4}));
  EXPECT_EQ(resolve_parallelism(0, 32, 16, 100), (std::pair<int, int>{1, 32}));
  EXPECT_EQ(resolve_parallelism(8, 1, 2, 3), (std::pair<int, int>{3, 1}));  // never more jobs than points
}

// ---------------------------------------------------------------------------------------------
// mu_c interpolation
//
// Formula (aggregate.hpp): with x = ln mu (log) or mu (linear) and the bracket f_i >= thr > f_{i+1},
// x_c = x_i + (thr - f_i) (x_{i+1} - x_i) / (f_{i+1} - f_i). On data that are exactly linear in
// the interpolation variable the crossing is exact, so the tolerance is round-off (1e-12 rel.).

TEST(SweepMuC, ExactOnLinearInLogMu) {
  // f = 0.9 - 0.25 log10(mu / 0.01) on mu = 0.01 * 2^k: f = 0.3 at log10(mu/0.01) = 2.4,
  // mu_c = 0.01 * 10^2.4 = 2.5119. The grid is geometric, so auto picks log.
  std::vector<FMuRow> rows;
  for (int k = 0; k <= 9; ++k) {
    const double mu = 0.01 * std::pow(2.0, k);
    rows.push_back(row(mu, 0.9 - 0.25 * std::log10(mu / 0.01), NAN, 1));
  }
  const MuC m = find_mu_c(10, rows, 0.3, Interp::Auto);
  EXPECT_EQ(m.interp, "log");
  EXPECT_EQ(m.flag, "ok");
  EXPECT_NEAR(m.mu_c, 0.01 * std::pow(10.0, 2.4), 1e-12 * m.mu_c);
  EXPECT_EQ(m.err_method, "bracket");  // one run per mu: no error bars
  EXPECT_DOUBLE_EQ(m.mu_lo, 1.28);     // the bracket 0.01 * 2^7 .. 0.01 * 2^8
  EXPECT_DOUBLE_EQ(m.mu_hi, 2.56);
  EXPECT_DOUBLE_EQ(m.mu_left, 1.28);
  EXPECT_DOUBLE_EQ(m.err, 0.5 * (2.56 - 1.28));
}

TEST(SweepMuC, ExactOnLinearInMuWithSemBand) {
  // f = 1 - 2 mu on mu = 0, 0.1, ..., 0.5 (linear grid): f = 0.3 at mu_c = 0.35. With sem = s at
  // every point, f + s and f - s cross at mu = (0.7 +- s) / 2, so err = s / 2 exactly.
  const double s = 0.04;
  std::vector<FMuRow> rows;
  for (int k = 0; k <= 5; ++k) rows.push_back(row(0.1 * k, 1 - 2 * (0.1 * k), s, 4));
  const MuC m = find_mu_c(10, rows, 0.3, Interp::Auto);
  EXPECT_EQ(m.interp, "linear");
  EXPECT_EQ(m.err_method, "sem");
  EXPECT_NEAR(m.mu_c, 0.35, 1e-12);
  EXPECT_NEAR(m.mu_lo, (0.7 - s) / 2, 1e-12);
  EXPECT_NEAR(m.mu_hi, (0.7 + s) / 2, 1e-12);
  EXPECT_NEAR(m.err, s / 2, 1e-12);
  // Forcing log interpolation on the same data gives a different (log-interpolated) value.
  std::vector<FMuRow> pos(rows.begin() + 1, rows.end());
  const MuC ml = find_mu_c(10, pos, 0.3, Interp::Log);
  EXPECT_EQ(ml.interp, "log");
  EXPECT_NEAR(ml.mu_c, std::exp(std::log(0.3) + 0.5 * (std::log(0.4) - std::log(0.3))), 1e-12);
}

TEST(SweepMuC, SmoothCurveOnFineLogGrid) {
  // f = 1 / (1 + (mu/mu0)^k): f = thr at mu_c = mu0 (1/thr - 1)^(1/k). Log-interpolated on 41
  // points per decade the error is second order in the spacing: tolerance 0.5% relative.
  const double mu0 = 0.05, k = 3, thr = 0.3;
  std::vector<FMuRow> rows;
  for (int i = 0; i <= 80; ++i) {
    const double mu = 0.01 * std::pow(10.0, i / 40.0);
    rows.push_back(row(mu, 1 / (1 + std::pow(mu / mu0, k)), NAN, 1));
  }
  const MuC m = find_mu_c(10, rows, thr, Interp::Auto);
  const double exact = mu0 * std::pow(1 / thr - 1, 1 / k);
  EXPECT_NEAR(m.mu_c, exact, 5e-3 * exact);
  EXPECT_LE(m.mu_left, exact);
  EXPECT_GE(m.mu_right, exact);
}

TEST(SweepMuC, NoCrossingFlags) {
  const MuC up =
      find_mu_c(0.1, {row(0.01, 0.9, NAN, 1), row(0.1, 0.8, NAN, 1), row(1, 0.7, NAN, 1)}, 0.3, Interp::Auto);
  EXPECT_EQ(up.flag, "always_collapses");
  EXPECT_TRUE(std::isnan(up.mu_c));
  EXPECT_DOUBLE_EQ(up.mu_max, 1.0);
  const MuC down = find_mu_c(40, {row(0.01, 0.1, NAN, 1), row(0.1, 0.0, NAN, 1)}, 0.3, Interp::Auto);
  EXPECT_EQ(down.flag, "always_stands");
  EXPECT_TRUE(std::isnan(down.mu_c));
  EXPECT_EQ(find_mu_c(10, {row(0.1, 0.5, NAN, 1)}, 0.3, Interp::Auto).flag, "single_mu");
  const MuC multi = find_mu_c(
      10, {row(0.01, 0.9, NAN, 1), row(0.02, 0.2, NAN, 1), row(0.04, 0.5, NAN, 1), row(0.08, 0.1, NAN, 1)},
      0.3, Interp::Linear);
  EXPECT_EQ(multi.flag, "multiple_crossings");
  EXPECT_EQ(multi.crossings, 3);
  EXPECT_NEAR(multi.mu_c, 0.01 + (0.3 - 0.9) * 0.01 / (0.2 - 0.9), 1e-12);  // the first falling one
  const MuC rising = find_mu_c(10, {row(0.1, 0.1, NAN, 1), row(0.2, 0.5, NAN, 1)}, 0.3, Interp::Linear);
  EXPECT_EQ(rising.flag, "rising");
  EXPECT_NEAR(rising.mu_c, 0.15, 1e-12);
}

TEST(SweepMuC, GeometricGridDetection) {
  EXPECT_TRUE(grid_is_geometric({0.01, 0.02, 0.04, 0.08, 0.16}));
  EXPECT_TRUE(grid_is_geometric({0.01, 0.02, 0.05, 0.1, 0.2, 0.5, 1}));
  EXPECT_FALSE(grid_is_geometric({0.1, 0.2, 0.3, 0.4}));
  EXPECT_FALSE(grid_is_geometric({0.0, 0.1, 0.2}));
  EXPECT_TRUE(grid_is_geometric({0.01, 1}));
  EXPECT_FALSE(grid_is_geometric({0.1, 0.2}));
}

// ---------------------------------------------------------------------------------------------
// Aggregation of hand-written summaries

namespace {
json summary(double l, double mu, double phi0, int seed, double f, double phi_settled, bool done = true) {
  json s;
  s["status"] = done ? "done" : "failed";
  s["config"] = {{"system", {{"length", l}, {"phi0", phi0}, {"rods", 1000}}},
                 {"contact", {{"mu", mu}}},
                 {"run", {{"seed", seed}}}};
  s["stages"] = json::array();
  s["stages"].push_back({{"name", "prepare"}, {"status", "done"}});
  s["stages"].push_back({{"name", "settle"},
                         {"status", "done"},
                         {"phi0", phi0},
                         {"phi_settled", phi_settled},
                         {"compaction", (phi_settled - phi0) / phi0}});
  if (done)
    s["stages"].push_back({{"name", "collapse"}, {"status", "done"}, {"f", f}, {"n_out", int(f * 1000)}});
  else
    s["stages"].push_back({{"name", "collapse"}, {"status", "failed"}, {"error", "blow-up"}});
  return s;
}

void put(const std::string& dir, const std::string& id, const json& s) {
  fs::create_directories(dir + "/runs/" + id);
  std::ofstream(dir + "/runs/" + id + "/summary.json") << s.dump(2);
}
}  // namespace

TEST(SweepAggregate, HandWrittenSummaries) {
  const std::string d = fresh_dir("aggregate");
  // l = 10: mu = 0.05 (f 0.6, 0.8), 0.1 (f 0.2, 0.0): crossing of the means 0.7 -> 0.1 at 0.3.
  put(d, "a", summary(10, 0.05, 0.42, 1, 0.6, 0.44));
  put(d, "b", summary(10, 0.05, 0.41, 2, 0.8, 0.43));
  put(d, "c", summary(10, 0.1, 0.42, 1, 0.2, 0.44));
  put(d, "e", summary(10, 0.1, 0.41, 2, 0.0, 0.43));
  put(d, "f", summary(10, 0.1, 0.41, 3, 0.5, 0.43, false));  // failed collapse: no f, settle counts
  // l = 0.1 collapses at every mu.
  put(d, "g", summary(0.1, 0.05, 0.6, 1, 0.9, 0.62));
  put(d, "h", summary(0.1, 0.1, 0.6, 1, 0.85, 0.62));
  fs::create_directories(d + "/runs/missing");  // a point without summary.json

  const AggregateResult r = aggregate_dir(d, 0.3, Interp::Auto);
  EXPECT_EQ(r.runs.size(), 7u);
  EXPECT_EQ(r.missing, 1u);
  ASSERT_EQ(r.f_mu.size(), 4u);
  const FMuRow& a = r.f_mu[2];  // sorted by l then mu: (0.1, 0.05), (0.1, 0.1), (10, 0.05), (10, 0.1)
  EXPECT_DOUBLE_EQ(a.l, 10);
  EXPECT_DOUBLE_EQ(a.mu, 0.05);
  EXPECT_EQ(a.f.n, 2u);
  EXPECT_NEAR(a.f.mean, 0.7, 1e-12);
  EXPECT_NEAR(a.f.std, std::sqrt(0.02), 1e-12);  // sample std of {0.6, 0.8}
  EXPECT_NEAR(a.f.sem, 0.1, 1e-12);
  EXPECT_EQ(r.f_mu[3].f.n, 2u);  // the failed run is left out

  ASSERT_EQ(r.mu_c.size(), 2u);
  EXPECT_EQ(r.mu_c[0].flag, "always_collapses");
  const MuC& m = r.mu_c[1];
  EXPECT_EQ(m.flag, "ok");
  // Two mu values a factor 2 apart are not "geometric" (that needs a factor >= 3): linear crossing
  // of the means 0.7 -> 0.1 at 0.3, with the f +- sem band (sem 0.1 at both points).
  EXPECT_EQ(m.interp, "linear");
  EXPECT_NEAR(m.mu_c, 0.05 + (0.3 - 0.7) * 0.05 / (0.1 - 0.7), 1e-12);
  const MuC lin = find_mu_c(10, {r.f_mu[2], r.f_mu[3]}, 0.3, Interp::Linear);
  EXPECT_NEAR(lin.mu_c, m.mu_c, 1e-15);
  EXPECT_EQ(lin.err_method, "sem");
  EXPECT_NEAR(m.mu_lo, 0.075, 1e-12);                    // f - sem = 0.6 -> 0.0 crosses 0.3 at 0.075
  EXPECT_NEAR(m.mu_hi, 0.05 + 0.5 * 0.05 / 0.6, 1e-12);  // f + sem = 0.8 -> 0.2

  ASSERT_EQ(r.compaction.size(), 6u);  // (l, mu, phi0) groups
  const std::string ccsv = slurp(d + "/aggregate/compaction.csv");
  EXPECT_NE(ccsv.find("l,mu,phi0,phi_settled"), std::string::npos);
  EXPECT_NE(ccsv.find("10,0.1,0.41,0.43,0,0.0487805,0,2"), std::string::npos) << ccsv;
  const std::string fcsv = slurp(d + "/aggregate/f_vs_mu.csv");
  EXPECT_NE(fcsv.find("10,0.05,0.7,0.1,0.141421,0.6,0.8,2,700"), std::string::npos) << fcsv;
  const std::string mcsv = slurp(d + "/aggregate/mu_c.csv");
  EXPECT_NE(mcsv.find("0.1,nan,nan,nan,nan,nan,nan,always_collapses"), std::string::npos) << mcsv;
  EXPECT_TRUE(fs::exists(d + "/aggregate/compaction.md"));
  EXPECT_TRUE(fs::exists(d + "/aggregate/runs.csv"));
}

// ---------------------------------------------------------------------------------------------
// Sweep directory and exports

TEST(SweepExecutor, DirectoryManifestConflictAndExports) {
  const std::string d = fresh_dir("dir");
  const SweepSpec s = parse("[sweep.vary]\n\"contact.mu\" = [0.05, 0.5]\n\"run.seed\" = [1, 2]\n");
  ExecOptions opt;
  opt.out = d + "/sw";
  opt.jobs = 2;
  opt.threads = 1;
  opt.exe = "/opt/rodpile";
  auto st = prepare_sweep_dir(s, opt);
  ASSERT_EQ(st.size(), 4u);
  for (const auto& x : st) EXPECT_EQ(x.status, "pending");
  const std::string cfg = opt.out + "/runs/mu0.5_seed2/config.input.toml";
  ASSERT_TRUE(fs::exists(cfg));
  EXPECT_EQ(parse_config_file(cfg).contact.mu, 0.5);
  const json m = json::parse(slurp(opt.out + "/sweep.json"));
  ASSERT_EQ(m["points"].size(), 4u);
  EXPECT_EQ(m["points"][3]["id"], "mu0.5_seed2");
  EXPECT_EQ(m["points"][3]["params"]["contact.mu"], 0.5);
  EXPECT_EQ(m["points"][3]["params"]["run.seed"], 2);
  EXPECT_EQ(m["points"][3]["dir"], "runs/mu0.5_seed2");

  // A finished point is recognised; a checkpoint makes another resumable.
  std::ofstream(opt.out + "/runs/mu0.05_seed1/summary.json")
      << R"({"stages": [{"status": "done"}], "status": "done"})";
  std::ofstream(opt.out + "/runs/mu0.05_seed2/checkpoint.bin") << "x";
  std::ofstream(opt.out + "/runs/mu0.5_seed1/summary.json") << R"({"stages": [{"status": "done"}]})";
  EXPECT_EQ(disk_state(opt.out + "/runs/mu0.05_seed1"), DiskState::Done);
  EXPECT_EQ(disk_state(opt.out + "/runs/mu0.05_seed2"), DiskState::Resumable);
  EXPECT_EQ(disk_state(opt.out + "/runs/mu0.5_seed1"), DiskState::Fresh);
  st = prepare_sweep_dir(s, opt);
  EXPECT_EQ(st[0].status, "done");
  EXPECT_EQ(st[1].status, "pending");

  // The same directory with a changed base is refused, and nothing is overwritten.
  const SweepSpec changed = parse_sweep_string(
      "[base.system]\nrods = 150\nlength = 2.0\naspect = 1.0\nphi0 = 0.2\n[base.settle]\nt_max = 200.0\n"
      "[sweep.vary]\n\"contact.mu\" = [0.05, 0.5]\n\"run.seed\" = [1, 2]\n",
      "<string>", ".");
  EXPECT_THROW(prepare_sweep_dir(changed, opt), ConfigError);
  EXPECT_EQ(parse_config_file(cfg).settle.t_max, 100.0);

  const std::string slurm = slurm_script(s, "/abs/sw", "/opt/rodpile", 4);
  EXPECT_NE(slurm.find("#SBATCH --array=0-3"), std::string::npos);
  EXPECT_NE(slurm.find("#SBATCH --cpus-per-task=4"), std::string::npos);
  EXPECT_NE(slurm.find("  mu0.5_seed2\n"), std::string::npos);
  EXPECT_NE(slurm.find("run --resume \"$d\""), std::string::npos);
  EXPECT_NE(slurm.find("run \"$d/config.input.toml\" --out \"$d\""), std::string::npos);
  const std::string jobs = parallel_jobs(s, "/abs/sw", "/opt/rodpile", 1);
  EXPECT_EQ(std::count(jobs.begin(), jobs.end(), '\n'), 4);
  EXPECT_NE(jobs.find("d='/abs/sw/runs/mu0.05_seed1'"), std::string::npos);
  EXPECT_TRUE(fs::exists(export_parallel(s, opt)));
  EXPECT_TRUE(fs::exists(export_slurm(s, opt)));
}
