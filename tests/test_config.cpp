// Tests for the configuration layer (src/config): defaults, error reporting, system resolution,
// TOML/JSON serialisation and the shipped example files.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>
#include <sstream>

#include "config/config.hpp"
#include "config/jamming_table.hpp"
#include "test_paths.hpp"

namespace rodpile {
namespace {

/// Parse text that must fail; return the full error message.
std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    parse_config_string(text, "test.toml", overrides);
  } catch (const ConfigError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected a ConfigError for:\n" << text;
  return "";
}

::testing::AssertionResult has(const std::string& msg, const std::vector<std::string>& parts) {
  for (const auto& p : parts)
    if (msg.find(p) == std::string::npos)
      return ::testing::AssertionFailure() << "'" << p << "' not in:\n" << msg;
  return ::testing::AssertionSuccess();
}

TEST(Config, DefaultsMatchPaperAndReference) {
  const RunConfig c = parse_config_string("", "empty.toml");
  // Paper, Model section: inter-particle k_n = 1, k_t = 2 k_n / 7, gamma = 0.01.
  EXPECT_EQ(c.contact.kn, 1.0);
  EXPECT_DOUBLE_EQ(c.contact.kt, 2.0 / 7.0);
  EXPECT_EQ(c.contact.gamma, 0.01);
  EXPECT_EQ(c.contact.mu, 0.1);
  // physics-reference §8: c_n = c_t = 0.5 (not in the paper).
  EXPECT_EQ(c.contact.cn, 0.5);
  EXPECT_EQ(c.contact.ct, 0.5);
  EXPECT_TRUE(c.contact.clip_normal);
  // Paper, particle-surface interactions: mu_W = 10, c_n = c_t = 2, same springs and gamma.
  EXPECT_TRUE(c.floor.enabled);
  EXPECT_EQ(c.floor.mu, 10.0);
  EXPECT_EQ(c.floor.cn, 2.0);
  EXPECT_EQ(c.floor.ct, 2.0);
  EXPECT_EQ(c.floor.kn, 1.0);
  EXPECT_DOUBLE_EQ(c.floor.kt, 2.0 / 7.0);
  EXPECT_EQ(c.floor.gamma, 0.01);
  // physics-reference §2: g = 1e-3, dt = 0.01, m = 1.
  EXPECT_EQ(c.gravity.g, 1e-3);
  EXPECT_EQ(c.gravity.direction, (std::array<double, 3>{0, 0, -1}));
  EXPECT_EQ(c.integration.dt, 0.01);
  EXPECT_EQ(c.integration.skin, 0.4);
  EXPECT_EQ(c.system.mass, 1.0);
  EXPECT_EQ(c.system.diameter, 1.0);
  EXPECT_EQ(c.system.length, 10.0);
  EXPECT_EQ(c.system.aspect, 3.0);
  // Paper: N = 18432 for a = 3; Table I phi0 = 0.42 for l = 10; collapse to t = 20000.
  EXPECT_EQ(c.system.rods, 18432);
  EXPECT_EQ(c.collapse.t_max, 20000.0);
  EXPECT_EQ(c.run.stages, (std::vector<std::string>{"prepare", "settle", "collapse"}));
  // FIRE (Bitzek et al. 2006), physics-reference §1.
  EXPECT_EQ(c.prepare.n_min, 5);
  EXPECT_EQ(c.prepare.f_inc, 1.1);
  EXPECT_EQ(c.prepare.f_dec, 0.5);
  EXPECT_EQ(c.prepare.alpha_start, 0.1);
  EXPECT_EQ(c.prepare.f_alpha, 0.99);
  EXPECT_EQ(c.prepare.force_tol, 1e-6);
  EXPECT_EQ(c.prepare, c.minimize);
  EXPECT_EQ(c.output.progress, "auto");
  // The empty file equals the finalized default struct.
  EXPECT_EQ(c, finalize_config(RunConfig{}));
}

TEST(Config, ReadsAllValueKinds) {
  const RunConfig c = parse_config_string(R"(
[run]
name = "abc"
seed = 42
threads = 2
stages = ["minimize", "dynamics"]
[system]
length = 20
rods = 2000
phi0 = 0.22
aspect = 1
[contact]
mu = 4e-2
clip_normal = false
[gravity]
direction = [0, 3, -4]
[prepare]
max_steps = 2e5
[output]
progress = "plain"
)",
                                          "kinds.toml");
  EXPECT_EQ(c.run.name, "abc");
  EXPECT_EQ(c.run.seed, 42u);
  EXPECT_EQ(c.run.threads, 2);
  EXPECT_EQ(c.run.stages, (std::vector<std::string>{"minimize", "dynamics"}));
  EXPECT_EQ(c.system.length, 20.0);  // integer accepted for a double
  EXPECT_EQ(c.contact.mu, 0.04);
  EXPECT_FALSE(c.contact.clip_normal);
  EXPECT_DOUBLE_EQ(c.gravity.direction[1], 0.6);  // normalised
  EXPECT_DOUBLE_EQ(c.gravity.direction[2], -0.8);
  EXPECT_EQ(c.prepare.max_steps, 200000);  // integral float accepted for an integer
  EXPECT_EQ(c.output.progress, "plain");
}

TEST(Config, SyntaxErrorHasFileLineColumn) {
  const std::string msg = error_of("[contact]\nmu = = 3\n");
  EXPECT_TRUE(has(msg, {"test.toml:2:", "syntax error"}));
}

TEST(Config, UnknownKeyNamesKeyLineAndAllowed) {
  const std::string msg = error_of("[run]\nseed = 3\n\n[contact]\nmu = 0.1\n\nfoo = 1\nmux = 0.2\n");
  EXPECT_TRUE(has(msg, {"unknown key 'foo' in [contact] at line 7", "allowed: kn, kt, cn, ct, mu, gamma"}));
  EXPECT_TRUE(has(msg, {"unknown key 'mux' in [contact] at line 8", "did you mean 'mu'?"}));
  EXPECT_TRUE(has(msg, {"2 configuration errors"}));
}

TEST(Config, UnknownTableAndTopLevelKey) {
  const std::string msg = error_of("mu = 0.1\n[contacts]\nmu = 0.2\n");
  EXPECT_TRUE(has(msg, {"unknown top-level key 'mu' at line 1"}));
  EXPECT_TRUE(has(msg, {"unknown table [contacts] at line 2", "did you mean 'contact'?"}));
}

TEST(Config, WrongTypeNamesKeyLineAndExpected) {
  const std::string msg = error_of(
      "[contact]\nmu = \"high\"\n[run]\nseed = 1.5\nstages = \"settle\"\n"
      "[floor]\nenabled = 1\n[gravity]\ndirection = [0, 1]\n");
  EXPECT_TRUE(has(msg, {"contact.mu (line 2): expected a number, got string"}));
  EXPECT_TRUE(has(msg, {"run.seed = 1.5 (line 4): expected an integer"}));
  EXPECT_TRUE(has(msg, {"run.stages (line 5): expected an array of strings, got string"}));
  EXPECT_TRUE(has(msg, {"floor.enabled (line 7): expected a boolean"}));
  EXPECT_TRUE(has(msg, {"gravity.direction (line 9): expected an array of 3 numbers"}));
  EXPECT_TRUE(has(msg, {"5 configuration errors"}));
}

TEST(Config, OutOfRangeNamesKeyValueLineAndRange) {
  const std::string msg = error_of(
      "[system]\nphi0 = 0.8\n[contact]\nmu = -0.1\nkn = 0\n[integration]\ndt = -1\n[run]\nstages = "
      "[\"prepare\", "
      "\"setle\"]\nthreads = -2\n[output]\nprogress = \"loud\"\n[prepare]\nf_dec = 1.5\n");
  EXPECT_TRUE(has(msg, {"system.phi0 = 0.8 (line 2) out of range: must be in (0, 0.74)"}));
  EXPECT_TRUE(has(msg, {"contact.mu = -0.1 (line 4) out of range: must be >= 0"}));
  EXPECT_TRUE(has(msg, {"contact.kn = 0 (line 5) out of range: must be > 0"}));
  EXPECT_TRUE(has(msg, {"integration.dt = -1 (line 7) out of range: must be in (0, 10]"}));
  EXPECT_TRUE(has(msg, {"run.stages contains \"setle\" (line 9)",
                        "prepare, settle, collapse, lift, dynamics, minimize", "did you mean 'settle'?"}));
  EXPECT_TRUE(has(msg, {"run.threads = -2 (line 10) out of range: must be in [0, 4096]"}));
  EXPECT_TRUE(has(
      msg, {"output.progress = \"loud\" (line 12) is not allowed: must be one of: auto, tty, plain, off"}));
  EXPECT_TRUE(has(msg, {"prepare.f_dec = 1.5 (line 14) out of range: must be in (0, 1)"}));
  // The collapse's f-settled stop (issue 27): a window of at least one step, a change in [0, 1].
  const std::string fm = error_of("[collapse]\nf_window = -5\nf_change = 1.5\n");
  EXPECT_TRUE(has(fm, {"collapse.f_window = -5 (line 2) out of range: must be >= 0"})) << fm;
  EXPECT_TRUE(has(fm, {"collapse.f_change = 1.5 (line 3) out of range: must be in [0, 1]"})) << fm;
  EXPECT_TRUE(has(error_of("[collapse]\nf_window = 0.001\n"),
                  {"collapse.f_window = 0.001 (line 2) out of range: shorter than one step"}));
}

TEST(Config, NanAndInfRejected) {
  const std::string msg = error_of("[contact]\nmu = nan\n[gravity]\ng = inf\ndirection = [0, nan, -1]\n");
  EXPECT_TRUE(has(msg, {"contact.mu = nan (line 2) is not a finite number: must be >= 0"}));
  EXPECT_TRUE(has(msg, {"gravity.g = inf (line 4) is not a finite number"}));
  EXPECT_TRUE(has(msg, {"gravity.direction", "(line 5)", "not a finite number"}));
}

TEST(Config, ZeroGravityDirectionRejected) {
  const std::string msg = error_of("[gravity]\ndirection = [0, 0, 0]\n");
  EXPECT_TRUE(has(msg, {"gravity.direction = [0, 0, 0] (line 2)", "non-zero"}));
}

TEST(Config, OtherCrossChecks) {
  EXPECT_TRUE(has(error_of("[system]\ndiameter = 2\n"), {"system.diameter = 2 (line 2)", "must be 1"}));
  EXPECT_TRUE(has(error_of("[system]\ndiameter = -1\n"),
                  {"system.diameter = -1 (line 2) out of range: must be > 0"}));
  EXPECT_TRUE(has(error_of("[run]\nname = \"a b\"\n"), {"run.name = \"a b\" (line 2)"}));
  EXPECT_TRUE(has(error_of("[run]\nstages = []\n"), {"run.stages (line 2) is empty"}));
  EXPECT_TRUE(has(error_of("[minimize]\ndt_max = 0.001\n"),
                  {"minimize.dt_max = 0.001 (line 2)", ">= minimize.dt_init"}));
  EXPECT_TRUE(has(error_of("[system]\nrods = 0\n"),
                  {"system.rods = 0 (line 2) out of range: must be in [1, 5e+07]"}));
  EXPECT_TRUE(
      has(error_of("[prepare]\nprotocol = \"squeeze\"\n"),
          {"prepare.protocol = \"squeeze\" (line 2) is not allowed: must be one of: compress, inflate"}));
  EXPECT_TRUE(has(error_of("[system]\nphi0 = 0.3\n[prepare]\nphi_start = 0.4\n"),
                  {"prepare.phi_start = 0.4 (line 4) out of range: must be <= system.phi0 = 0.3"}));
}

// prepare.phi_start resolves to min(phi0, start_contacts v_p / v_ex, 0.25) (random contact equation,
// v_ex = 4 pi/3 + 2 pi l + pi l^2 / 2 for d = 1): l = 40, 3 contacts -> 3 x 31.9395 / 2768.79.
TEST(Config, PhiStartFromTheRandomContactEquation) {
  const RunConfig c =
      parse_config_string("[system]\nlength = 40.0\nphi0 = 0.1\nrods = 2000\naspect = 1.0\n", "x");
  ASSERT_TRUE(c.prepare.phi_start.has_value());
  EXPECT_NEAR(*c.prepare.phi_start, 3 * 31.93953 / 2768.786, 1e-6);
  const RunConfig s = parse_config_string("[system]\nlength = 0.0\nphi0 = 0.3\nrods = 200\n", "x");
  EXPECT_DOUBLE_EQ(*s.prepare.phi_start, 0.25);  // spheres: 3 v_p / v_ex = 3/8, capped at 0.25
}

TEST(Config, AllErrorsCollectedAtOnce) {
  try {
    parse_config_string("[contact]\nmu = -1\ncn = -1\nfoo = 2\n[floor]\nmu = \"x\"\n", "many.toml");
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.errors().size(), 4u) << e.what();
    EXPECT_TRUE(has(e.what(), {"4 configuration errors in many.toml"}));
  }
}

// ----- N / phi0 / lx derivation -------------------------------------------------------------
// v_p = pi d^2 l / 4 + pi d^3 / 6 and V = a lx^3 (ly = lx, lz = a lx), with N v_p = phi0 V.

double vp(double l) { return std::numbers::pi * l / 4.0 + std::numbers::pi / 6.0; }

TEST(Config, RodVolume) {
  EXPECT_NEAR(rod_volume(10, 1), 8.37758, 1e-5);  // physics-reference §2 table
  EXPECT_NEAR(rod_volume(40, 1), 31.9395, 1e-4);
  EXPECT_NEAR(rod_volume(0, 1), std::numbers::pi / 6, 1e-15);
}

TEST(Config, DeriveLxFromRodsAndPhi0) {
  const RunConfig c = parse_config_string("[system]\nlength = 10\nrods = 6144\nphi0 = 0.42\naspect = 1\n");
  const SystemGeometry g = resolve_system(c);
  EXPECT_EQ(g.rods, 6144);
  EXPECT_NEAR(g.lx, std::cbrt(6144 * vp(10) / 0.42), 1e-12);
  EXPECT_NEAR(g.lx, 49.7, 0.05);  // physics-reference §2 box table
  EXPECT_EQ(g.ly, g.lx);
  EXPECT_NEAR(g.lz, g.lx, 1e-12);
  EXPECT_NEAR(g.phi0, 0.42, 1e-12);
  EXPECT_EQ(*c.system.lx, g.lx);  // stored resolved
}

TEST(Config, DerivePhi0FromRodsAndLx) {
  const RunConfig c = parse_config_string("[system]\nlength = 20\nrods = 18432\nlx = 75\n");
  const SystemGeometry g = resolve_system(c);
  EXPECT_NEAR(g.phi0, 18432 * vp(20) / (3 * 75.0 * 75 * 75), 1e-12);
  EXPECT_NEAR(g.lz, 225.0, 1e-12);
}

TEST(Config, DeriveRodsFromPhi0AndLx) {
  const RunConfig c = parse_config_string("[system]\nlength = 40\nphi0 = 0.1\nlx = 125\n");
  const SystemGeometry g = resolve_system(c);
  EXPECT_EQ(g.rods, std::llround(0.1 * 3 * 125.0 * 125 * 125 / vp(40)));
  EXPECT_NEAR(g.phi0, g.rods * vp(40) / (3 * 125.0 * 125 * 125), 1e-15);  // actual phi after rounding N
  EXPECT_NEAR(g.phi0, 0.1, 1e-5);
}

TEST(Config, DefaultsFillMissingSystemInputs) {
  // Nothing given: N = 18432, phi0 = 0.42.
  SystemGeometry g = resolve_system(parse_config_string(""));
  EXPECT_EQ(g.rods, SystemSection::kDefaultRods);
  EXPECT_NEAR(g.phi0, SystemSection::kDefaultPhi0, 1e-12);
  // Only lx: phi0 default, N derived.
  g = resolve_system(parse_config_string("[system]\nlx = 50\n"));
  EXPECT_EQ(g.rods, std::llround(0.42 * 3 * 125000 / vp(10)));
  // Only rods: phi0 default.
  g = resolve_system(parse_config_string("[system]\nrods = 1000\naspect = 1\n"));
  EXPECT_NEAR(g.lx, std::cbrt(1000 * vp(10) / 0.42), 1e-12);
  // Only phi0: N default.
  g = resolve_system(parse_config_string("[system]\nphi0 = 0.3\n"));
  EXPECT_EQ(g.rods, 18432);
  EXPECT_NEAR(g.phi0, 0.3, 1e-12);
}

TEST(Config, ConsistentTripleAcceptedInconsistentRejected) {
  const double lx = std::cbrt(6144 * vp(10) / (0.42 * 3));
  std::ostringstream ok;
  ok.precision(17);
  ok << "[system]\nrods = 6144\nphi0 = 0.42\nlx = " << lx << "\n";
  EXPECT_EQ(resolve_system(parse_config_string(ok.str())).rods, 6144);
  const std::string msg = error_of("[system]\nrods = 18432\nphi0 = 0.42\nlx = 49.7\n");
  EXPECT_TRUE(has(msg, {"system.rods = 18432 (line 2)", "system.phi0 = 0.42 (line 3)",
                        "system.lx = 49.7 (line 4)", "inconsistent", "give only two of the three"}));
}

TEST(Config, RodTooLongForBox) {
  // lx >= 2 (l + d + skin) = 2 (40 + 1 + 0.4) = 82.8
  std::string msg = error_of("[system]\nlength = 40\nlx = 80\nphi0 = 0.1\n");
  EXPECT_TRUE(has(msg, {"system.lx = 80 (line 3)", "rod too long for the periodic box", "82.8"}));
  // Derived lx: names where it came from.
  msg = error_of("[system]\nlength = 40\nrods = 100\nphi0 = 0.1\naspect = 1\n");
  EXPECT_TRUE(has(msg, {"derived from rods = 100 and phi0 = 0.1", "(line 2)", "rod too long", "82.8"}));
  // Exactly at the limit is fine.
  EXPECT_NO_THROW(parse_config_string("[system]\nlength = 40\nlx = 82.8\nphi0 = 0.1\n"));
}

TEST(Config, DerivedPhi0OutOfRange) {
  const std::string msg = error_of("[system]\nrods = 100000\nlx = 30\n");
  EXPECT_TRUE(has(msg, {"system.phi0 = N v_p / V", "out of range: must be in (0, 0.74)"}));
}

TEST(Config, WarnsBelowThreeRodLengths) {
  const RunConfig c = parse_config_string("[system]\nlength = 40\nlx = 90\nphi0 = 0.1\naspect = 1\n");
  const auto w = config_warnings(c);
  ASSERT_FALSE(w.empty());
  EXPECT_TRUE(has(w[0], {"system.lx = 90", "3 * length = 120"}));
  // The defaults (l = 10, phi0 = 0.42, the paper's Table 1) warn only that 0.42 is above the
  // compress protocol's measured jamming density for l = 10 (about 0.41).
  const auto d = config_warnings(parse_config_string(""));
  ASSERT_EQ(d.size(), 1u);
  EXPECT_TRUE(has(d[0], {"system.phi0 = 0.42", "measured jamming density"}));
}

// Issue 31, item 7: phi0 above the measured jamming density of the protocol (the table in
// src/config/jamming_table.cpp, from results/jamming/) is a warning, not an error: the paper too
// prepares "as much as possible". l = 40: compress jams near 0.13, inflate near 0.09.
TEST(Config, WarnsAbovePrepareJamming) {
  auto warns = [](const std::string& toml) {
    for (const auto& w : config_warnings(parse_config_string(toml)))
      if (w.find("measured jamming density") != std::string::npos) return w;
    return std::string();
  };
  const std::string sys = "[system]\nlength = 40\nrods = 2600\naspect = 1\n";
  EXPECT_TRUE(
      has(warns(sys + "phi0 = 0.14\n"), {"system.phi0 = 0.14", "prepare.protocol = \"compress\"", "l = 40"}));
  EXPECT_EQ(warns(sys + "phi0 = 0.1\n"), "");
  EXPECT_TRUE(has(warns(sys + "phi0 = 0.1\n[prepare]\nprotocol = \"inflate\"\n"), {"\"inflate\""}));
  // A given state is not prepared by the protocol: no warning.
  EXPECT_EQ(warns(sys + "phi0 = 0.14\n[run]\nstages = [\"settle\"]\n"), "");
  EXPECT_GT(measured_jamming_phi("compress", 40.0), measured_jamming_phi("inflate", 40.0));
  // Beyond the table: the random contact number of l = 40 is kept, so phi_J falls like 1/l.
  // phi v_ex / v_p equal at l = 40 and 80: the ratio is (v_p / v_ex)(80) / (v_p / v_ex)(40) = 0.5203.
  const auto vp_over_vex = [](double l) {
    const double pi = std::numbers::pi;
    return (pi * l / 4 + pi / 6) / (4 * pi / 3 + 2 * pi * l + pi * l * l / 2);
  };
  EXPECT_NEAR(measured_jamming_phi("compress", 80.0) / measured_jamming_phi("compress", 40.0),
              vp_over_vex(80) / vp_over_vex(40), 1e-12);
}

// ----- overrides, serialisation ------------------------------------------------------------

TEST(Config, OverridesApplyAfterFile) {
  const RunConfig c =
      parse_config_string("[contact]\nmu = 0.1\n", "f.toml", {"contact.mu = 0.05", "run.seed=7"});
  EXPECT_EQ(c.contact.mu, 0.05);
  EXPECT_EQ(c.run.seed, 7u);
  const std::string msg = error_of("", {"contact.mu = -1"});
  EXPECT_TRUE(has(msg, {"contact.mu = -1 (line 1 of override 'contact.mu = -1') out of range"}));
  EXPECT_TRUE(
      has(error_of("", {"contact.muu = 1"}), {"unknown key 'muu' in [contact] at line 1 of override"}));
}

TEST(Config, TomlRoundTrip) {
  const RunConfig a = parse_config_string(R"(
[run]
name = "rt"
seed = 123456789
stages = ["prepare", "settle", "dynamics", "collapse"]
[system]
length = 40
rods = 2000
phi0 = 0.1
aspect = 1
from = "a \"quoted\" path\\x.bin"
[contact]
mu = 0.07
kt = 0.3
[gravity]
direction = [0.1, 0.2, -1]
[prepare]
max_steps = 12345
[output]
vtk = true
progress = "off"
[[walls]]
type = "cone"
point = [5, 5, 0]
radius = 3.0
slope = 0.5
z_lo = 0.0
z_hi = 40.0
move_stage = "settle"
move_time = 100.0
[[walls]]
name = "lid"
normal = [0, 0, -2]
point = [0, 0, 60]
velocity = [0, 0, -0.01]
stages = ["dynamics"]
)",
                                          "rt.toml");
  ASSERT_EQ(a.walls.size(), 2u);
  EXPECT_EQ(a.walls[0].name, "wall1");    // the default name
  EXPECT_EQ(a.walls[1].normal[2], -1.0);  // normalised
  const std::string text = to_toml(a);
  const RunConfig b = parse_config_string(text, "resolved.toml");
  EXPECT_EQ(a, b) << text;
  EXPECT_EQ(to_toml(b), text);
  // Defaults and the default job round-trip too.
  EXPECT_EQ(parse_config_string(to_toml(RunConfig{})), finalize_config(RunConfig{}));
  EXPECT_EQ(parse_config_string(to_toml(default_job())), default_job());
  // Every key is written.
  for (const auto& k : config_keys()) {
    const std::string key = k.substr(k.find('.') + 1);
    EXPECT_NE(text.find("\n" + key + " = "), std::string::npos) << k;
  }
}

TEST(Config, JsonHasEverySectionAndDerived) {
  const RunConfig c = default_job();
  const nlohmann::json j = to_json(c);
  EXPECT_EQ(j["contact"]["mu"], 0.1);
  EXPECT_EQ(j["system"]["rods"], 1400);
  EXPECT_EQ(j["run"]["stages"].size(), 3u);
  EXPECT_NEAR(j["derived"]["lz"].get<double>(), *c.system.lx * c.system.aspect, 1e-12);
  for (const auto& k : config_keys()) {
    const auto dot = k.find('.');
    if (k.substr(0, dot) == "walls") continue;  // an array, below
    EXPECT_TRUE(j[k.substr(0, dot)].contains(k.substr(dot + 1))) << k;
  }
  EXPECT_TRUE(j["walls"].is_array() && j["walls"].empty());
  RunConfig w = c;
  w.walls.resize(1);
  w.walls[0].type = "cylinder";
  w.walls[0].radius = 5;
  const nlohmann::json jw = to_json(finalize_config(w));
  ASSERT_EQ(jw["walls"].size(), 1u);
  EXPECT_EQ(jw["walls"][0]["name"], "wall1");
  for (const auto& k : config_keys())
    if (k.rfind("walls.", 0) == 0) {
      EXPECT_TRUE(jw["walls"][0].contains(k.substr(6))) << k;
    }
}

TEST(Config, DefaultJobIsReducedAndValid) {
  const RunConfig c = default_job();
  const SystemGeometry g = resolve_system(c);
  EXPECT_GE(g.rods, 800);
  EXPECT_LE(g.rods, 1500);
  EXPECT_EQ(c.system.length, 10.0);
  EXPECT_EQ(c.system.aspect, 1.0);
  EXPECT_EQ(c.collapse.t_max, 1500.0);  // over by t ~ 1000 for l = 10, mu = 0.1 (paper)
  EXPECT_GE(g.lx, 3 * c.system.length);
  EXPECT_TRUE(config_warnings(c).empty());
}

// ----- shipped files -----------------------------------------------------------------------

TEST(Config, AllExamplesParse) {
  namespace fs = std::filesystem;
  const fs::path dir = fs::path(rodpile::testing::source_dir()) / "examples";
  int n = 0;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.path().extension() != ".toml") continue;
    if (e.path().parent_path().filename() == "sweeps") continue;  // sweep files, not run configs
    ++n;
    SCOPED_TRACE(e.path().string());
    RunConfig c;
    ASSERT_NO_THROW(c = parse_config_file(e.path().string())) << [&] {
      try {
        parse_config_file(e.path().string());
      } catch (const std::exception& ex) {
        return std::string(ex.what());
      }
      return std::string();
    }();
    const SystemGeometry g = resolve_system(c);
    const auto folder = e.path().parent_path().filename();
    const bool reduced = folder == "reduced" || folder == "central";
    if (reduced) {
      EXPECT_GE(g.rods, 1000);
      EXPECT_LE(g.rods, 3000);  // reduced and central-result configs run in minutes to an hour
    } else if (folder == "walls") {
      // Containers: small piles, minutes on a core (the tube-lift sweep runs ten seeds per height).
      EXPECT_TRUE(c.tube.diameter > 0.0 || !c.walls.empty());
      EXPECT_LE(g.rods, 3000);
    } else if (folder == "paper_a1") {
      // The paper's f(mu) columns: cubic (a = 1) with its smallest N = 6144 and L_x > 3 l.
      EXPECT_EQ(g.rods, 6144);
      EXPECT_EQ(c.system.aspect, 1.0);
      EXPECT_GE(g.lx, 3 * c.system.length);
    } else {
      EXPECT_EQ(g.rods, 18432);
      EXPECT_EQ(c.system.aspect, 3.0);
      EXPECT_GE(g.lx, 3 * c.system.length);  // the paper's L_x > 3 l
      // The a = 3 column's fall makes transient overlaps beyond the default guard of d/2 (the
      // campaign's table1_l40_phi0.10 stopped at t = 433 with 0.5 d): every paper-size example
      // that settles raises it, as the a = 1 columns of paper_a1 do.
      EXPECT_GE(c.integration.max_overlap, 0.9);
    }
  }
  EXPECT_GE(n, 22);
  const RunConfig f2 = parse_config_file((dir / "fig2_l40_mu0.1.toml").string());
  EXPECT_EQ(f2.system.length, 40.0);
  EXPECT_EQ(f2.contact.mu, 0.1);
  EXPECT_NEAR(*f2.system.phi0, 0.1, 1e-12);
  EXPECT_EQ(parse_config_file((dir / "fig3_l40_mu0.04.toml").string()).contact.mu, 0.04);
  EXPECT_NEAR(*parse_config_file((dir / "fig10_l10_mu0.1.toml").string()).system.phi0, 0.42, 1e-12);
}

TEST(Config, DocsMentionEveryKey) {
  std::ifstream in(std::filesystem::path(rodpile::testing::source_dir()) / "docs" / "config.md");
  ASSERT_TRUE(in) << "docs/config.md missing";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  for (const auto& k : config_keys()) EXPECT_NE(doc.find("`" + k + "`"), std::string::npos) << k;
}

TEST(Config, DocsExamplesBehaveAsDocumented) {
  std::ifstream in(std::filesystem::path(rodpile::testing::source_dir()) / "docs" / "config.md");
  ASSERT_TRUE(in);
  std::vector<std::string> blocks;
  std::string line, cur;
  bool inside = false;
  while (std::getline(in, line)) {
    if (!inside && line == "```toml") {
      inside = true;
      cur.clear();
    } else if (inside && line == "```") {
      inside = false;
      blocks.push_back(cur);
    } else if (inside) {
      cur += line + "\n";
    }
  }
  ASSERT_GE(blocks.size(), 2u);
  // The first block is the documented error example (4 errors).
  try {
    parse_config_string(blocks.front(), "run.toml");
    FAIL() << "error example parsed";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.errors().size(), 4u) << e.what();
  }
  // The last is the complete example.
  const RunConfig c = parse_config_string(blocks.back(), "docs/config.md");
  EXPECT_NEAR(*c.system.lx, 125.2, 0.05);
  EXPECT_EQ(c.contact.mu, 0.1);
}

TEST(Config, MissingFileIsAConfigError) {
  EXPECT_THROW(parse_config_file("/nonexistent/run.toml"), ConfigError);
}

// ----- [[walls]] ---------------------------------------------------------------------------

TEST(Config, WallErrorsNameTheTableKeyValueAndRange) {
  // Each message names walls[k].key, the value, the line and what is allowed.
  EXPECT_TRUE(
      has(error_of("[[walls]]\ntype = \"cylinder\"\nradus = 3\n"),
          {"unknown key 'radus' in walls[1] ([[walls]] table 1) at line 3", "did you mean 'radius'?"}));
  EXPECT_TRUE(has(error_of("[[walls]]\ntype = \"tube\"\n"),
                  {"walls[1].type = \"tube\" (line 2)", "must be one of: plane, rect, cylinder, cone"}));
  EXPECT_TRUE(has(error_of("[[walls]]\ntype = \"cylinder\"\n"),
                  {"walls[1].radius = 0", "must be > 0 for a cylinder"}));
  EXPECT_TRUE(has(error_of("[[walls]]\ntype = \"cylinder\"\nradius = 2\nslope = 0.1\n"),
                  {"walls[1].slope = 0.1 (line 4)", "must be 0 for a cylinder"}));
  EXPECT_TRUE(has(error_of("[[walls]]\ntype = \"cone\"\nradius = 2\nslope = 0.5\n"),
                  {"walls[1].z_lo = (unset)", "apex height point.z - radius / slope = -4"}));
  EXPECT_TRUE(has(error_of("[[walls]]\ntype = \"cone\"\nradius = 2\nslope = 0.5\nz_lo = -5\n"),
                  {"walls[1].z_lo = -5 (line 5)"}));
  EXPECT_TRUE(has(error_of("[[walls]]\nnormal = [0, 0, 0]\n"),
                  {"walls[1].normal = [0, 0, 0] (line 2) out of range: must be a non-zero vector"}));
  EXPECT_TRUE(has(error_of("[[walls]]\nname = \"a\"\n[[walls]]\nname = \"a\"\n"),
                  {"walls[2].name = \"a\" (line 4)", "walls[1] has the same name"}));
  EXPECT_TRUE(has(error_of("[[walls]]\nname = \"a b\"\n"), {"walls[1].name = \"a b\"", "letters, digits"}));
  EXPECT_TRUE(
      has(error_of("[[walls]]\nmu = -1\n"), {"walls[1].mu = -1 (line 2) out of range: must be >= 0"}));
  EXPECT_TRUE(
      has(error_of("[[walls]]\nstages = [\"prepare\"]\n"),
          {"walls[1].stages contains \"prepare\"", "must be one of: settle, collapse, lift, dynamics"}));
  EXPECT_TRUE(
      has(error_of("[[walls]]\nmove_stage = \"dynamics\"\n"),
          {"walls[1].move_stage = \"dynamics\"", "not among run.stages (prepare, settle, collapse)"}));
  EXPECT_TRUE(has(error_of("[[walls]]\nz_lo = 1\n"), {"walls[1].z_lo = 1", "apply to cylinders and cones"}));
  EXPECT_TRUE(has(error_of("[walls]\nmu = 1\n"), {"'walls' at line 1 must be an array of tables"}));
  EXPECT_TRUE(has(error_of("[[walls]]\ntype = \"rect\"\nsize_u = 2\n"),
                  {"walls[1].size_v = 0", "must be > 0 for a rect"}));
  EXPECT_TRUE(has(error_of("[[walls]]\ntype = \"rect\"\nsize_u = 2\nsize_v = 2\nedge = [0, 0, 3]\n"),
                  {"walls[1].edge = [0, 0, 3] (line 5)", "must not be parallel to normal"}));
  const RunConfig rc = parse_config_string(
      "[[walls]]\ntype = \"rect\"\nsize_u = 2\nsize_v = 1\nnormal = [0, 1, 1]\nedge = [1, 1, 0]\n");
  EXPECT_NEAR(rc.walls[0].edge[0], std::sqrt(2.0 / 3.0), 1e-15);  // (1, 1/2, -1/2) made unit
  EXPECT_NEAR(rc.walls[0].edge[0] * rc.walls[0].normal[0] + rc.walls[0].edge[1] * rc.walls[0].normal[1] +
                  rc.walls[0].edge[2] * rc.walls[0].normal[2],
              0.0, 1e-15);
  EXPECT_TRUE(has(error_of("", {"walls.mu = 1"}), {"must be an array of tables"}));
}

TEST(Config, WallsOfAnOverrideReplaceTheFilesList) {
  const RunConfig c = parse_config_string("[[walls]]\nname = \"a\"\n[[walls]]\nname = \"b\"\n", "w.toml",
                                          {"[[walls]]\nname = \"c\"\ntype = \"cylinder\"\nradius = 4"});
  ASSERT_EQ(c.walls.size(), 1u);
  EXPECT_EQ(c.walls[0].name, "c");
  EXPECT_EQ(c.walls[0].radius, 4.0);
  EXPECT_TRUE(parse_config_string("walls = []\n").walls.empty());
  // config_diff names the wall list as one key.
  const auto d = config_diff(parse_config_string(""), c);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].key, "walls");
}

}  // namespace
}  // namespace rodpile
