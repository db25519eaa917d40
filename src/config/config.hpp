#pragma once
// Run configuration: the TOML input file, its validation, and its serialisation.
//
// Units throughout: rod diameter d = 1, normal stiffness k_n = 1, rod mass m = 1, time
// tau = sqrt(m / k_n). Every field below names its unit in brackets. The reasoning behind each
// default is in docs/config.md (it cites the paper and docs/physics-reference.md sections).
//
// Usage:
//   RunConfig cfg = parse_config_file("run.toml");   // throws ConfigError listing every problem
//   SystemGeometry g = resolve_system(cfg);          // N, phi0, box edges
//   std::string resolved = to_toml(cfg);             // parse_config_string(resolved) == cfg
#include <array>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace rodpile {

/// All configuration problems found in one input, reported together (one per line in what()).
class ConfigError : public std::runtime_error {
 public:
  ConfigError(const std::string& source, std::vector<std::string> errors);
  /// The individual messages, each naming key, line and the allowed values.
  const std::vector<std::string>& errors() const { return errors_; }

 private:
  std::vector<std::string> errors_;
};

/// [run]: identity of the run and the stage sequence.
struct RunSection {
  std::string name = "rodpile";  ///< run name, used for output file names; [A-Za-z0-9._-]+
  std::uint64_t seed = 1;        ///< RNG seed for the random placement [-]; 0 .. 2^63-1
  int threads = 0;               ///< OpenMP threads [-]; 0 = OpenMP default (all cores / OMP_NUM_THREADS)
  /// Stages run in order; each of prepare, settle, collapse, dynamics, minimize.
  std::vector<std::string> stages{"prepare", "settle", "collapse"};
  bool operator==(const RunSection&) const = default;
};

/// [system]: rods and box. Any two of rods / phi0 / lx fix the third (see resolve_system).
struct SystemSection {
  /// Default N when neither rods nor lx is given: the paper's a = 3 columns (N = 18432).
  static constexpr std::int64_t kDefaultRods = 18432;
  /// Default phi0 when phi0 cannot be derived: Table I, l = 10.
  static constexpr double kDefaultPhi0 = 0.42;

  std::optional<std::int64_t> rods;  ///< number of rods N [-]; 1 .. 5e7
  std::optional<double> phi0;        ///< initial volume fraction N v_p / (L_x L_y L_z) [-]; (0, 0.74)
  std::optional<double> lx;          ///< lateral box edge L_x = L_y [d]
  double aspect = 3.0;               ///< column aspect a = L_z / L_x [-]
  double length = 10.0;              ///< backbone length l (cylinder without caps) [d]; 0 .. 1000
  double diameter = 1.0;             ///< rod diameter d [d]; must be 1 (it is the length unit)
  double mass = 1.0;                 ///< rod mass m [m]; 1 for every l (physics-reference §2)
  std::string from;                  ///< state file to start from instead of generating; "" = generate
  bool operator==(const SystemSection&) const = default;
};

/// [contact]: rod-rod spring-dashpot contact with Coulomb friction and viscous rolling torque.
struct ContactSection {
  double kn = 1.0;                      ///< normal stiffness k_n [k_n] (defines the unit)
  double kt = 2.0 / 7.0;                ///< tangential stiffness k_t [k_n]
  double cn = 0.5;                      ///< normal damping c_n [sqrt(m k_n)]
  double ct = 0.5;                      ///< tangential damping c_t [sqrt(m k_n)]
  double mu = 0.1;                      ///< Coulomb friction coefficient [-]
  double gamma = 0.01;                  ///< rolling + twisting viscosity gamma [k_n d^2 tau]
  bool clip_normal = true;              ///< never let the normal force become attractive
  std::string coulomb_rule = "spring";  ///< "spring" or "lammps" (physics/contact_law.hpp, CoulombRule)
  bool operator==(const ContactSection&) const = default;
};

/// [floor]: cap-floor contact (only the two end caps interact with the plane z = floor).
struct FloorSection {
  bool enabled = true;                  ///< floor present in settle / collapse / dynamics
  double kn = 1.0;                      ///< normal stiffness [k_n]
  double kt = 2.0 / 7.0;                ///< tangential stiffness [k_n]
  double cn = 2.0;                      ///< normal damping [sqrt(m k_n)] (paper: "overdamped")
  double ct = 2.0;                      ///< tangential damping [sqrt(m k_n)]
  double mu = 10.0;                     ///< wall friction mu_W [-] (paper: large-friction limit)
  double gamma = 0.01;                  ///< rolling + twisting viscosity [k_n d^2 tau]
  bool clip_normal = true;              ///< never let the normal force become attractive
  std::string coulomb_rule = "spring";  ///< "spring" or "lammps", as contact.coulomb_rule
  bool operator==(const FloorSection&) const = default;
};

/// [[walls]]: a wall besides the floor (physics/wall.hpp, docs/walls.md); any number, in file
/// order. Like the floor it acts on the end caps; its law defaults to the floor's damping with the
/// rods' friction (the paper has no other wall: see docs/config.md).
struct WallSection {
  std::string name;  ///< [A-Za-z0-9_-]+, unique; "" = "wall<k>" (k = 1, 2, ... in file order)
  /// "plane", "rect" (a finite plate, touched from both sides, edges and corners too), "cylinder"
  /// (the inside, vertical axis) or "cone" (a hopper)
  std::string type = "plane";
  std::array<double, 3> point{0, 0, 0};  ///< plane: a point on it; cylinder, cone: a point on the axis [d]
  std::array<double, 3> normal{0, 0,
                               1};      ///< plane: normal towards the rods; rect: its normal (normalised) [-]
  std::array<double, 3> edge{1, 0, 0};  ///< rect: direction of its first side (made normal to `normal`) [-]
  double size_u = 0;                    ///< rect: side length along edge [d]
  double size_v = 0;                    ///< rect: side length along normal x edge [d]
  double radius = 0;                    ///< cylinder, cone: radius at z = point.z [d]
  double slope = 0;                     ///< cone: dR/dz, the tangent of the half-opening angle [-]
  std::optional<double> z_lo;           ///< cylinder, cone: lowest height spanned at rest [d]; unset = none
  std::optional<double> z_hi;           ///< cylinder, cone: highest height spanned at rest [d]; unset = none
  double kn = 1.0;                      ///< normal stiffness [k_n]
  double kt = 2.0 / 7.0;                ///< tangential stiffness [k_n]
  double cn = 2.0;                      ///< normal damping [sqrt(m k_n)] (the floor's)
  double ct = 2.0;                      ///< tangential damping [sqrt(m k_n)] (the floor's)
  double mu = 0.1;                      ///< friction coefficient [-] (contact.mu's default)
  double gamma = 0.01;                  ///< rolling + twisting viscosity [k_n d^2 tau]
  bool clip_normal = true;              ///< never let the normal force become attractive
  std::string coulomb_rule = "spring";  ///< "spring" or "lammps", as contact.coulomb_rule
  std::array<double, 3> velocity{0, 0, 0};  ///< translation velocity while it moves [d/tau]
  std::string move_stage;                   ///< the stage at whose start it begins to move; "" = never
  double move_delay = 0;                    ///< how long after that start [tau]
  std::optional<double> move_time;          ///< how long it moves [tau]; unset = to the end of the run
  /// The stages it is present in (a wall not listed in a stage is removed for that stage, its
  /// contacts forgotten); each of settle, collapse, lift, dynamics.
  std::vector<std::string> stages{"settle", "collapse", "lift", "dynamics"};
  bool operator==(const WallSection&) const = default;
};

/// [gravity]
struct GravitySection {
  double g = 1e-3;                            ///< acceleration [k_n d / m]
  std::array<double, 3> direction{0, 0, -1};  ///< unit vector (normalised on load; must be non-zero)
  bool operator==(const GravitySection&) const = default;
};

/// [integration]
struct IntegrationSection {
  double dt = 0.01;             ///< MD time step [tau]
  double skin = 0.4;            ///< Verlet-list skin [d]
  bool allow_large_dt = false;  ///< run even if the engine's stability check rejects dt
  double max_overlap = 0.5;     ///< blow-up guard: stop when any overlap exceeds this [d]
  bool operator==(const IntegrationSection&) const = default;
};

/// [prepare] and [minimize]: FIRE energy minimisation (frictionless, no gravity, no floor).
/// It stops as soon as either the largest overlap <= max_overlap or the largest |F| and |tau|
/// <= force_tol (a jammed packing cannot remove its overlaps), or after max_steps.
struct MinimizeSection {
  double max_overlap = 1e-3;        ///< largest remaining overlap delta [d]
  double force_tol = 1e-6;          ///< largest |F| [k_n d] and |tau| [k_n d^2]
  std::int64_t max_steps = 200000;  ///< FIRE iterations [-]
  double dt_init = 0.01;            ///< initial FIRE step [tau]
  double dt_max = 0.1;              ///< largest FIRE step [tau] (10 x integration.dt)
  std::int64_t n_min = 5;           ///< downhill steps before dt may grow [-]
  double f_inc = 1.1;               ///< dt growth factor [-]
  double f_dec = 0.5;               ///< dt shrink factor on uphill steps [-]
  double alpha_start = 0.1;         ///< initial velocity-mixing parameter [-]
  double f_alpha = 0.99;            ///< alpha decay factor [-]
  bool operator==(const MinimizeSection&) const = default;
};

/// [prepare]: the FIRE keys plus the protocol that makes the packing (src/protocol/prepare.hpp).
struct PrepareSection : MinimizeSection {
  /// "compress" (RSA + stepwise compression), "inflate", or "pour" (the tube-lift experiment:
  /// RSA inside the tube at system.phi0, no compression; needs tube.diameter > 0)
  std::string protocol = "compress";
  /// compress: RSA start density; unset = random_contact_phi(shape, start_contacts), capped at phi0 [-]
  std::optional<double> phi_start;
  double start_contacts = 3.0;          ///< compress: mean random overlaps per rod that sets phi_start [-]
  double growth = 0.02;                 ///< compress: relative phi increase per step [-]
  std::int64_t step_max_steps = 20000;  ///< compress: FIRE iterations per intermediate step [-]
  /// inflate: grow the rods from grow_start * d to d in this many minimised stages before the
  /// final minimisation (0 = minimise the random placement directly) [-]
  std::int64_t grow_stages = 6;
  double grow_start = 0.2;  ///< inflate: starting diameter fraction of the inflation [-]
  bool operator==(const PrepareSection&) const = default;
};

/// The "at rest" test shared by the integrating stages: all criteria must hold continuously for
/// `window`, checked every `check_interval`.
struct RestCriteria {
  double ke = 1e-10;            ///< kinetic energy per rod, translational + rotational [k_n d^2]
  double speed = 1e-5;          ///< largest COM speed [d / tau]
  double window = 50.0;         ///< time the criteria must hold [tau]
  double check_interval = 1.0;  ///< how often they are evaluated [tau]
  /// The creep plateau, for a column that keeps creeping and never meets the strict criteria:
  /// the stage also ends when the mean KE per rod over the last plateau_window is at most
  /// plateau_ke and has fallen by less than the fraction plateau_drop since the window before.
  double plateau_window = 0.0;  ///< [tau]; 0 = off
  double plateau_ke = 1e-8;     ///< [k_n d^2 per rod]
  double plateau_drop = 0.1;    ///< [-]
  bool operator==(const RestCriteria&) const = default;
};

/// [settle]: gravity + friction + floor, periodic in x and y, until at rest or t_max.
struct SettleSection {
  double t_max = 5000.0;  ///< longest settling time [tau]
  RestCriteria rest;      ///< TOML keys rest_ke, rest_speed, rest_window, check_interval
  bool operator==(const SettleSection&) const = default;
};

/// [collapse]: y periodicity removed; records N_out(t).
struct CollapseSection {
  double t_max = 20000.0;       ///< collapse duration [tau] (paper: t = 20000)
  bool until_rest = false;      ///< stop early once at rest (off: metastable columns avalanche late)
  RestCriteria rest;            ///< TOML keys rest_ke, rest_speed, rest_window, check_interval
  double nout_interval = 10.0;  ///< how often N_out(t) is recorded [tau]; 0 = only at the end
  /// f settled: the stage also ends at the first stage time k f_window (k >= 2: the first window
  /// is the transient) at which f = N_out/N differs by at most f_change from its value at
  /// (k - 1) f_window. For columns that creep without coming to rest; the paper states no end for
  /// its f(mu) scan.
  double f_window = 0.0;    ///< [tau]; 0 = off
  double f_change = 0.002;  ///< [-] (a fraction of N)
  bool operator==(const CollapseSection&) const = default;
};

/// [tube]: the tube-lift experiment (docs/walls.md): with diameter > 0 the settle stage carves a
/// cylinder of that diameter out of the prepared packing (rods not wholly inside are removed),
/// opens x and y, and settles the rods inside a tube (a vertical cylinder wall on the box's centre
/// line, from the floor up) with its own law; the lift stage then lifts it (or removes it).
struct TubeSection {
  double diameter = 0.0;  ///< D [d]; 0 = no tube
  /// Height of the carved column above the bottom of the prepared box [d]: rods reaching higher
  /// are removed too (piles shorter than the periodic box allows); 0 = the box's height.
  double height = 0.0;
  double kn = 1.0;           ///< normal stiffness [k_n]
  double kt = 2.0 / 7.0;     ///< tangential stiffness [k_n]
  double cn = 2.0;           ///< normal damping [sqrt(m k_n)] (the floor's)
  double ct = 2.0;           ///< tangential damping [sqrt(m k_n)] (the floor's)
  double mu = 0.1;           ///< rod-tube friction [-]
  double gamma = 0.01;       ///< rolling + twisting viscosity [k_n d^2 tau]
  double lift_speed = 0.01;  ///< the lift stage raises the tube at this speed [d/tau]; 0 = removed at once
  /// The pile counts as collapsed when more than this fraction of its rods ends with the centre
  /// outside the tube's radius [-].
  double collapse_f = 0.05;
  bool operator==(const TubeSection&) const = default;
};

/// [lift]: the tube goes (lifted at tube.lift_speed, or removed); records N_out(t) of the rods
/// whose centre lies outside the tube's radius, into lift_nout.csv.
struct LiftSection {
  double t_max = 5000.0;        ///< duration [tau]
  bool until_rest = true;       ///< stop once at rest (after the tube has cleared the pile)
  RestCriteria rest;            ///< TOML keys rest_ke, rest_speed, rest_window, check_interval
  double nout_interval = 10.0;  ///< how often N_out(t) is recorded [tau]; 0 = only at the end
  bool operator==(const LiftSection&) const = default;
};

/// [dynamics]: generic plain integration with the boundaries the previous stage left.
struct DynamicsSection {
  double t_max = 1000.0;    ///< duration [tau]
  bool until_rest = false;  ///< stop early once at rest
  RestCriteria rest;        ///< TOML keys rest_ke, rest_speed, rest_window, check_interval
  bool operator==(const DynamicsSection&) const = default;
};

/// [output]
struct OutputSection {
  double thermo_interval = 10.0;       ///< thermo lines [tau]; 0 = off
  double dump_interval = 100.0;        ///< trajectory frames [tau]; 0 = off
  bool dump_gzip = false;              ///< gzip the trajectory dumps
  bool vtk = false;                    ///< also write VTK files with each dump
  bool contacts = true;                ///< write a contact dump with each dump
  double checkpoint_interval = 600.0;  ///< checkpoint every this many wall-clock seconds [s]; 0 = off
  double checkpoint_every = 0.0;       ///< checkpoint every this much simulated time [tau]; 0 = off
  double slip_window = 10.0;           ///< contacts' slip accumulates over this long before each frame [tau];
                                       ///< 0 = since each contact formed
  std::string progress = "auto";       ///< auto | tty | plain | off
  bool operator==(const OutputSection&) const = default;
};

/// The complete run configuration. A default-constructed RunConfig holds the defaults with
/// rods/phi0/lx not yet resolved; parse_config_* and finalize_config return resolved ones.
struct RunConfig {
  RunSection run;
  SystemSection system;
  ContactSection contact;
  FloorSection floor;
  std::vector<WallSection> walls;  ///< [[walls]], in file order
  GravitySection gravity;
  IntegrationSection integration;
  PrepareSection prepare;
  SettleSection settle;
  CollapseSection collapse;
  TubeSection tube;
  LiftSection lift;
  DynamicsSection dynamics;
  MinimizeSection minimize;
  OutputSection output;
  bool operator==(const RunConfig&) const = default;
};

/// The stage names accepted in run.stages.
const std::vector<std::string>& allowed_stages();

/// Rod and box numbers derived from [system].
struct SystemGeometry {
  std::int64_t rods = 0;          ///< N
  double phi0 = 0;                ///< actual initial volume fraction N v_p / (lx ly lz)
  double lx = 0, ly = 0, lz = 0;  ///< box edges [d]
  double rod_volume = 0;          ///< v_p = pi d^2 l / 4 + pi d^3 / 6 [d^3]
};

/// Spherocylinder volume v_p = pi d^2 l / 4 + pi d^3 / 6.
double rod_volume(double length, double diameter);

/// Resolve N, phi0 and the box from [system], with V = a lx^3 and N v_p = phi0 V:
///   rods + phi0 -> lx = cbrt(N v_p / (phi0 a));   rods + lx -> phi0 = N v_p / (a lx^3);
///   phi0 + lx  -> N = round(phi0 a lx^3 / v_p);   all three must agree to max(1, 1e-3 N) rods;
///   only one given: the other of rods/phi0 takes its default (kDefaultRods, kDefaultPhi0).
/// The returned phi0 is always the actual N v_p / V. Throws ConfigError when inconsistent,
/// out of range, or when lx < 2 (l + d + skin) (rod too long for the minimum-image convention).
SystemGeometry resolve_system(const RunConfig& cfg);

/// Parse a TOML file. Errors (syntax with file:line:column, unknown keys, wrong types, values out
/// of range, inconsistent system) are collected and thrown as one ConfigError. Each override is a
/// TOML snippet such as "contact.mu = 0.05", applied after the file (command-line --set).
RunConfig parse_config_file(const std::string& path, const std::vector<std::string>& overrides = {});
/// Same, for TOML text; source_name is used in messages.
RunConfig parse_config_string(std::string_view text, std::string_view source_name = "<string>",
                              const std::vector<std::string>& overrides = {});

/// Validate a programmatically built config, resolve rods/phi0/lx and normalise the gravity
/// direction. Throws ConfigError (without line numbers) on any problem.
RunConfig finalize_config(RunConfig cfg);

/// Non-fatal advice (e.g. lx < 3 l, which the paper advises against). Empty when all is well.
std::vector<std::string> config_warnings(const RunConfig& cfg);

/// The fully resolved configuration as TOML (every key, defaults filled in, rods/phi0/lx
/// resolved). parse_config_string(to_toml(c)) == finalize_config(c).
std::string to_toml(const RunConfig& cfg);

/// The same content as JSON (sections as objects), plus "derived": ly, lz, rod_volume.
nlohmann::json to_json(const RunConfig& cfg);

/// One key whose value differs between two configurations (values as TOML-like text).
struct ConfigChange {
  std::string key;  ///< "section.key"
  std::string before, after;
};
/// The keys that differ between `a` and `b`, in file order.
std::vector<ConfigChange> config_diff(const RunConfig& a, const RunConfig& b);

/// Every "section.key" the parser accepts, in file order (for --help and the docs test).
std::vector<std::string> config_keys();

/// A reduced column collapse (l = 10, a = 1, N = 1200, phi0 = 0.35, mu = 0.1) meant to finish
/// in a few minutes on 2 cores. Already finalized. All its numbers live in this one function.
RunConfig default_job();

}  // namespace rodpile
