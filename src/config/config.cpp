// Run configuration: schema, TOML reader, validation, system resolution, serialisation.
//
// One schema (fields()) lists every key with a pointer to its RunConfig member and its allowed
// range. The reader, the range checks, to_toml, to_json and config_keys all walk that list, so a
// key added there is parsed, checked, written and documented-tested in one go.
#include "config/config.hpp"

#include <toml++/toml.h>

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <tuple>
#include <type_traits>
#include <variant>

#include "config/jamming_table.hpp"
#include "core/state.hpp"

namespace rodpile {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
/// Highest default RSA start density: random sequential addition of spheres saturates at
/// phi = 0.382 (Torquato et al.), and near it each rod needs thousands of trials.
constexpr double kRsaPhiMax = 0.25;
/// Most steps a duration may take: 2^53, where the step count is still exact as a double.
constexpr double kMaxSteps = 9007199254740992.0;

// ---------------------------------------------------------------------------------------------
// Number formatting

/// Shortest text that reads back to the same double.
std::string num(double v) {
  char buf[64];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

/// A few significant digits (for measured or derived values in messages).
std::string num3(double v, int digits = 3) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*g", digits, v);
  return buf;
}

/// A TOML float literal: shortest round-trip digits, always recognisable as a float.
std::string toml_float(double v) {
  std::string s = num(v);
  if (s.find_first_of(".eni") == std::string::npos) s += ".0";
  return s;
}

std::string toml_string(const std::string& s) {
  std::string out = "\"";
  for (unsigned char ch : s) {
    switch (ch) {
      case '"':
        out += "\\\"";
        break;
      case '\\':
        out += "\\\\";
        break;
      case '\n':
        out += "\\n";
        break;
      case '\t':
        out += "\\t";
        break;
      case '\r':
        out += "\\r";
        break;
      default:
        if (ch < 0x20 || ch == 0x7f) {
          char buf[8];
          std::snprintf(buf, sizeof buf, "\\u%04x", ch);
          out += buf;
        } else {
          out += static_cast<char>(ch);
        }
    }
  }
  return out + "\"";
}

std::string join(const std::vector<std::string>& v, std::string_view sep) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) {
    if (i) out += sep;
    out += v[i];
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// Schema

/// Allowed values of one key: an interval (each end open or closed, possibly infinite) or, for
/// strings and string lists, a set of names.
struct Check {
  double lo = -kInf, hi = kInf;
  bool lo_open = false, hi_open = false;
  const std::vector<std::string>* one_of = nullptr;

  bool ok(double v) const {
    if (!std::isfinite(v)) return false;
    if (lo_open ? !(v > lo) : !(v >= lo)) return false;
    if (hi_open ? !(v < hi) : !(v <= hi)) return false;
    return true;
  }
  bool ok(const std::string& s) const {
    return !one_of || std::find(one_of->begin(), one_of->end(), s) != one_of->end();
  }
  std::string describe() const {
    if (one_of) return "must be one of: " + join(*one_of, ", ");
    const bool has_lo = std::isfinite(lo), has_hi = std::isfinite(hi);
    if (has_lo && has_hi)
      return std::string("must be in ") + (lo_open ? "(" : "[") + num(lo) + ", " + num(hi) +
             (hi_open ? ")" : "]");
    if (has_lo) return std::string("must be ") + (lo_open ? "> " : ">= ") + num(lo);
    if (has_hi) return std::string("must be ") + (hi_open ? "< " : "<= ") + num(hi);
    return "must be a finite number";
  }
};

Check any() { return {}; }
Check ge(double lo) { return {lo, kInf, false, false, nullptr}; }
Check gt(double lo) { return {lo, kInf, true, false, nullptr}; }
Check closed(double lo, double hi) { return {lo, hi, false, false, nullptr}; }
Check open(double lo, double hi) { return {lo, hi, true, true, nullptr}; }
Check gt_le(double lo, double hi) { return {lo, hi, true, false, nullptr}; }
Check one_of(const std::vector<std::string>& names) { return {-kInf, kInf, false, false, &names}; }

const std::vector<std::string> kStages{"prepare", "settle", "collapse", "lift", "dynamics", "minimize"};
const std::vector<std::string> kProgress{"auto", "tty", "plain", "off"};

using FieldRef =
    std::variant<double*, std::int64_t*, std::uint64_t*, int*, bool*, std::string*, std::vector<std::string>*,
                 std::array<double, 3>*, std::optional<double>*, std::optional<std::int64_t>*>;

struct Field {
  std::string section;
  std::string key;
  FieldRef ref;
  Check check;
  std::string unit;  ///< written as a comment by to_toml
  std::string dotted() const { return section + "." + key; }
};

const std::vector<std::string> kSections{"run",         "system",   "contact",  "floor",    "gravity",
                                         "integration", "prepare",  "settle",   "collapse", "tube",
                                         "lift",        "dynamics", "minimize", "output"};

void add_minimize(std::vector<Field>& f, const std::string& s, MinimizeSection& m) {
  f.push_back({s, "max_overlap", &m.max_overlap, gt(0), "d"});
  f.push_back({s, "force_tol", &m.force_tol, gt(0), "k_n d (forces), k_n d^2 (torques)"});
  f.push_back({s, "max_steps", &m.max_steps, closed(1, 1e12), "iterations"});
  f.push_back({s, "dt_init", &m.dt_init, gt(0), "tau"});
  f.push_back({s, "dt_max", &m.dt_max, gt(0), "tau"});
  f.push_back({s, "n_min", &m.n_min, closed(0, 1e6), "steps"});
  f.push_back({s, "f_inc", &m.f_inc, gt_le(1, 10), "-"});
  f.push_back({s, "f_dec", &m.f_dec, open(0, 1), "-"});
  f.push_back({s, "alpha_start", &m.alpha_start, open(0, 1), "-"});
  f.push_back({s, "f_alpha", &m.f_alpha, gt_le(0, 1), "-"});
}

const std::vector<std::string> kProtocols{"compress", "inflate", "pour"};
const std::vector<std::string> kCoulombRules{"spring", "lammps"};

void add_prepare(std::vector<Field>& f, PrepareSection& p) {
  add_minimize(f, "prepare", p);
  f.push_back({"prepare", "protocol", &p.protocol, one_of(kProtocols), ""});
  f.push_back(
      {"prepare", "phi_start", &p.phi_start, open(0, 0.74), "volume fraction; unset = from start_contacts"});
  f.push_back({"prepare", "start_contacts", &p.start_contacts, gt_le(0, 20), "random overlaps per rod"});
  f.push_back({"prepare", "growth", &p.growth, gt_le(0, 1), "relative phi step"});
  f.push_back({"prepare", "step_max_steps", &p.step_max_steps, closed(1, 1e12), "iterations"});
  f.push_back({"prepare", "grow_stages", &p.grow_stages, closed(0, 100), "stages"});
  f.push_back({"prepare", "grow_start", &p.grow_start, gt_le(0, 1), "-"});
}

/// A contact law's keys, in this order (the [contact], [floor], [tube] and [[walls]] tables);
/// clip_normal and coulomb_rule where the table has them.
template <class Law>
void add_law(std::vector<Field>& f, const std::string& s, Law& l) {
  f.push_back({s, "kn", &l.kn, gt(0), "k_n"});
  f.push_back({s, "kt", &l.kt, ge(0), "k_n"});
  f.push_back({s, "cn", &l.cn, ge(0), "sqrt(m k_n)"});
  f.push_back({s, "ct", &l.ct, ge(0), "sqrt(m k_n)"});
  f.push_back({s, "mu", &l.mu, ge(0), "-"});
  f.push_back({s, "gamma", &l.gamma, ge(0), "k_n d^2 tau"});
  if constexpr (requires { l.clip_normal; }) {
    f.push_back({s, "clip_normal", &l.clip_normal, any(), "no attractive normal force"});
    f.push_back({s, "coulomb_rule", &l.coulomb_rule, one_of(kCoulombRules), ""});
  }
}

void add_rest(std::vector<Field>& f, const std::string& s, RestCriteria& r) {
  f.push_back({s, "rest_ke", &r.ke, ge(0), "k_n d^2 per rod"});
  f.push_back({s, "rest_speed", &r.speed, ge(0), "d/tau"});
  f.push_back({s, "rest_window", &r.window, ge(0), "tau"});
  f.push_back({s, "check_interval", &r.check_interval, gt(0), "tau"});
  f.push_back({s, "plateau_window", &r.plateau_window, ge(0), "tau; 0 = off"});
  f.push_back({s, "plateau_ke", &r.plateau_ke, ge(0), "k_n d^2 per rod"});
  f.push_back({s, "plateau_drop", &r.plateau_drop, closed(0, 1), "-"});
}

std::vector<Field> fields(RunConfig& c) {
  std::vector<Field> f;
  f.push_back({"run", "name", &c.run.name, any(), "[A-Za-z0-9._-]+"});
  f.push_back({"run", "seed", &c.run.seed, ge(0), "-"});
  f.push_back({"run", "threads", &c.run.threads, closed(0, 4096), "0 = OpenMP default"});
  f.push_back({"run", "stages", &c.run.stages, one_of(kStages), "run in order"});

  f.push_back({"system", "rods", &c.system.rods, closed(1, 5e7), "N"});
  f.push_back({"system", "phi0", &c.system.phi0, open(0, 0.74), "volume fraction"});
  f.push_back({"system", "lx", &c.system.lx, gt(0), "d; L_y = L_x"});
  f.push_back({"system", "aspect", &c.system.aspect, gt_le(0, 100), "L_z / L_x"});
  f.push_back({"system", "length", &c.system.length, closed(0, 1000), "d"});
  f.push_back({"system", "diameter", &c.system.diameter, gt(0), "d (must be 1)"});
  f.push_back({"system", "mass", &c.system.mass, closed(1e-100, 1e100), "m"});
  f.push_back({"system", "from", &c.system.from, any(), "state file; \"\" = generate"});

  add_law(f, "contact", c.contact);

  f.push_back({"floor", "enabled", &c.floor.enabled, any(), ""});
  add_law(f, "floor", c.floor);

  f.push_back({"gravity", "g", &c.gravity.g, ge(0), "k_n d / m"});
  f.push_back({"gravity", "direction", &c.gravity.direction, any(), "unit vector"});

  f.push_back({"integration", "dt", &c.integration.dt, gt_le(0, 10), "tau"});
  f.push_back({"integration", "skin", &c.integration.skin, gt_le(0, 100), "d"});
  f.push_back({"integration", "allow_large_dt", &c.integration.allow_large_dt, any(), ""});
  f.push_back({"integration", "max_overlap", &c.integration.max_overlap, gt_le(0, 1), "d"});

  add_prepare(f, c.prepare);

  f.push_back({"settle", "t_max", &c.settle.t_max, gt(0), "tau"});
  add_rest(f, "settle", c.settle.rest);

  f.push_back({"collapse", "t_max", &c.collapse.t_max, gt(0), "tau"});
  f.push_back({"collapse", "until_rest", &c.collapse.until_rest, any(), ""});
  add_rest(f, "collapse", c.collapse.rest);
  f.push_back({"collapse", "nout_interval", &c.collapse.nout_interval, ge(0), "tau; 0 = only at the end"});
  f.push_back({"collapse", "f_window", &c.collapse.f_window, ge(0), "tau; 0 = off"});
  f.push_back({"collapse", "f_change", &c.collapse.f_change, closed(0, 1), "fraction of N"});

  f.push_back({"tube", "diameter", &c.tube.diameter, ge(0), "d; 0 = no tube"});
  f.push_back({"tube", "height", &c.tube.height, ge(0), "d; 0 = the box's height"});
  add_law(f, "tube", c.tube);
  f.push_back({"tube", "lift_speed", &c.tube.lift_speed, ge(0), "d/tau; 0 = removed at once"});
  f.push_back({"tube", "collapse_f", &c.tube.collapse_f, open(0, 1), "fraction of rods outside"});

  f.push_back({"lift", "t_max", &c.lift.t_max, gt(0), "tau"});
  f.push_back({"lift", "until_rest", &c.lift.until_rest, any(), ""});
  add_rest(f, "lift", c.lift.rest);
  f.push_back({"lift", "nout_interval", &c.lift.nout_interval, ge(0), "tau; 0 = only at the end"});

  f.push_back({"dynamics", "t_max", &c.dynamics.t_max, gt(0), "tau"});
  f.push_back({"dynamics", "until_rest", &c.dynamics.until_rest, any(), ""});
  add_rest(f, "dynamics", c.dynamics.rest);

  add_minimize(f, "minimize", c.minimize);

  f.push_back({"output", "thermo_interval", &c.output.thermo_interval, ge(0), "tau; 0 = off"});
  f.push_back({"output", "dump_interval", &c.output.dump_interval, ge(0), "tau; 0 = off"});
  f.push_back({"output", "dump_gzip", &c.output.dump_gzip, any(), ""});
  f.push_back({"output", "vtk", &c.output.vtk, any(), ""});
  f.push_back({"output", "contacts", &c.output.contacts, any(), "contact dump with each dump"});
  f.push_back(
      {"output", "checkpoint_interval", &c.output.checkpoint_interval, ge(0), "wall seconds; 0 = off"});
  f.push_back({"output", "checkpoint_every", &c.output.checkpoint_every, ge(0), "tau; 0 = off"});
  f.push_back({"output", "slip_window", &c.output.slip_window, ge(0), "tau; 0 = since each contact formed"});
  f.push_back({"output", "progress", &c.output.progress, one_of(kProgress), ""});
  return f;
}

const std::vector<std::string> kWallTypes{"plane", "rect", "cylinder", "cone"};
const std::vector<std::string> kWallStages{"settle", "collapse", "lift", "dynamics"};

/// "walls[k]" (k from 1): the name of the k-th [[walls]] table in messages and Locations.
std::string wall_label(std::size_t k) { return "walls[" + std::to_string(k + 1) + "]"; }

/// The keys of one [[walls]] table, with section = its label.
std::vector<Field> wall_fields(WallSection& w, const std::string& s) {
  std::vector<Field> f;
  f.push_back({s, "name", &w.name, any(), "[A-Za-z0-9_-]+; \"\" = wall<k>"});
  f.push_back({s, "type", &w.type, one_of(kWallTypes), ""});
  f.push_back({s, "point", &w.point, any(), "d"});
  f.push_back({s, "normal", &w.normal, any(), "plane: towards the rods"});
  f.push_back({s, "edge", &w.edge, any(), "rect: its first side"});
  f.push_back({s, "size_u", &w.size_u, ge(0), "d; rect: along edge"});
  f.push_back({s, "size_v", &w.size_v, ge(0), "d; rect: along normal x edge"});
  f.push_back({s, "radius", &w.radius, ge(0), "d; cylinder, cone: at z = point.z"});
  f.push_back({s, "slope", &w.slope, any(), "cone: dR/dz"});
  f.push_back({s, "z_lo", &w.z_lo, any(), "d; cylinder, cone; unset = unbounded"});
  f.push_back({s, "z_hi", &w.z_hi, any(), "d; cylinder, cone; unset = unbounded"});
  add_law(f, s, w);
  f.push_back({s, "velocity", &w.velocity, any(), "d/tau, while it moves"});
  f.push_back({s, "move_stage", &w.move_stage, any(), "\"\" = never moves"});
  f.push_back({s, "move_delay", &w.move_delay, ge(0), "tau after move_stage starts"});
  f.push_back({s, "move_time", &w.move_time, gt(0), "tau; unset = to the end"});
  f.push_back({s, "stages", &w.stages, one_of(kWallStages), "present in"});
  return f;
}

/// fields(c) and those of every wall (what the range checks walk).
std::vector<Field> all_fields(RunConfig& c) {
  std::vector<Field> f = fields(c);
  for (std::size_t k = 0; k < c.walls.size(); ++k) {
    std::vector<Field> w = wall_fields(c.walls[k], wall_label(k));
    f.insert(f.end(), w.begin(), w.end());
  }
  return f;
}

std::vector<std::string> keys_of(const std::vector<Field>& fs, const std::string& section) {
  std::vector<std::string> out;
  for (const auto& f : fs)
    if (f.section == section) out.push_back(f.key);
  return out;
}

/// Levenshtein distance, for "did you mean" hints.
std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

std::string suggestion(const std::string& name, const std::vector<std::string>& candidates) {
  std::string best;
  std::size_t best_d = 3;  // only suggest close matches (distance <= 2)
  for (const auto& c : candidates) {
    const std::size_t dist = edit_distance(name, c);
    if (dist < best_d) best_d = dist, best = c;
  }
  return best.empty() ? "" : " (did you mean '" + best + "'?)";
}

// ---------------------------------------------------------------------------------------------
// Reading TOML into the struct

/// Where each key came from, for messages: "line 4" or "line 1 of override 'contact.mu=-1'".
using Locations = std::map<std::string, std::string>;

std::string at(const Locations& loc, const std::string& dotted) {
  auto it = loc.find(dotted);
  return it == loc.end() ? "" : " (" + it->second + ")";
}

std::string type_name(const toml::node& n) {
  std::ostringstream os;
  os << n.type();
  return os.str();
}

class Reader {
 public:
  Reader(std::vector<Field>& fs, std::vector<WallSection>& walls, Locations& loc,
         std::vector<std::string>& errors)
      : fields_(fs), walls_(walls), loc_(loc), errors_(errors) {}

  /// Read one parsed document. origin describes it in messages ("" for the main file).
  void read(const toml::table& root, const std::string& origin) {
    origin_ = origin;
    for (auto&& [k, node] : root) {
      const std::string name(k.str());
      const std::string where = line_of(k.source());
      if (name == "walls") {
        read_walls(node, where);
        continue;
      }
      if (std::find(kSections.begin(), kSections.end(), name) == kSections.end()) {
        if (node.is_table())
          errors_.push_back("unknown table [" + name + "] at " + where + suggestion(name, kSections) +
                            "; allowed: " + join(kSections, ", ") + " and the array [[walls]]");
        else
          errors_.push_back("unknown top-level key '" + name + "' at " + where +
                            "; keys belong in one of the tables " + join(kSections, ", "));
        continue;
      }
      if (!node.is_table()) {
        errors_.push_back("'" + name + "' at " + where + " must be a table [" + name + "], got " +
                          type_name(node));
        continue;
      }
      loc_[name] = where;
      const std::vector<std::string> allowed = keys_of(fields_, name);
      for (auto&& [k2, value] : *node.as_table()) {
        const std::string key(k2.str());
        auto it = std::find_if(fields_.begin(), fields_.end(),
                               [&](const Field& f) { return f.section == name && f.key == key; });
        if (it == fields_.end()) {
          errors_.push_back("unknown key '" + key + "' in [" + name + "] at " + line_of(k2.source()) +
                            suggestion(key, allowed) + "; allowed: " + join(allowed, ", "));
          continue;
        }
        const std::string vwhere = line_of(value.source());
        if (read_value(*it, value, vwhere)) loc_[it->dotted()] = vwhere;
      }
    }
  }

 private:
  /// [[walls]]: each document that has it replaces the whole list (an override too).
  void read_walls(const toml::node& node, const std::string& where) {
    const toml::array* arr = node.as_array();
    if (!arr || (!arr->empty() && !arr->is_array_of_tables())) {
      errors_.push_back("'walls' at " + where +
                        " must be an array of tables, one [[walls]] table per wall; got " + type_name(node));
      return;
    }
    walls_.assign(arr->size(), WallSection{});
    for (std::size_t k = 0; k < arr->size(); ++k) {
      const std::string label = wall_label(k);
      std::vector<Field> wf = wall_fields(walls_[k], label);
      const std::vector<std::string> allowed = keys_of(wf, label);
      loc_[label] = line_of((*arr)[k].source());
      for (auto&& [k2, value] : *(*arr)[k].as_table()) {
        const std::string key(k2.str());
        auto it = std::find_if(wf.begin(), wf.end(), [&](const Field& f) { return f.key == key; });
        if (it == wf.end()) {
          errors_.push_back("unknown key '" + key + "' in " + label + " ([[walls]] table " +
                            std::to_string(k + 1) + ") at " + line_of(k2.source()) +
                            suggestion(key, allowed) + "; allowed: " + join(allowed, ", "));
          continue;
        }
        const std::string vwhere = line_of(value.source());
        if (read_value(*it, value, vwhere)) loc_[it->dotted()] = vwhere;
      }
    }
  }

  std::string line_of(const toml::source_region& src) const {
    std::string s = "line " + std::to_string(src.begin.line);
    if (!origin_.empty()) s += " of " + origin_;
    return s;
  }

  void type_error(const Field& f, const std::string& where, const std::string& expected,
                  const toml::node& n) {
    errors_.push_back(f.dotted() + " (" + where + "): expected " + expected + ", got " + type_name(n));
  }

  std::optional<double> as_double(const toml::node& n) {
    if (auto v = n.as_floating_point()) return v->get();
    if (auto v = n.as_integer()) return static_cast<double>(v->get());
    return std::nullopt;
  }

  /// Integers, or floats holding an exact integer (2e5 for max_steps).
  std::optional<std::int64_t> as_int(const Field& f, const toml::node& n, const std::string& where) {
    if (auto v = n.as_integer()) return v->get();
    if (auto v = n.as_floating_point()) {
      const double x = v->get();
      if (std::isfinite(x) && std::floor(x) == x && std::fabs(x) < 9.007199254740992e15)
        return static_cast<std::int64_t>(x);
      errors_.push_back(f.dotted() + " = " + num(x) + " (" + where + "): expected an integer");
      return std::nullopt;
    }
    type_error(f, where, "an integer", n);
    return std::nullopt;
  }

  bool int_in(const Field& f, std::int64_t v, const std::string& where) {
    if (!f.check.ok(static_cast<double>(v))) {
      errors_.push_back(f.dotted() + " = " + std::to_string(v) + " (" + where +
                        ") out of range: " + f.check.describe());
      return false;
    }
    return true;
  }

  bool read_value(const Field& f, const toml::node& n, const std::string& where) {
    return std::visit(
        [&](auto* p) -> bool {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, double> || std::is_same_v<T, std::optional<double>>) {
            auto v = as_double(n);
            if (!v) return type_error(f, where, "a number", n), false;
            *p = *v;
          } else if constexpr (std::is_same_v<T, std::int64_t> ||
                               std::is_same_v<T, std::optional<std::int64_t>>) {
            auto v = as_int(f, n, where);
            if (!v) return false;
            *p = *v;
          } else if constexpr (std::is_same_v<T, int> || std::is_same_v<T, std::uint64_t>) {
            // Narrower or unsigned: range-check before converting.
            auto v = as_int(f, n, where);
            if (!v || !int_in(f, *v, where)) return false;
            *p = static_cast<T>(*v);
          } else if constexpr (std::is_same_v<T, bool>) {
            auto v = n.as_boolean();
            if (!v) return type_error(f, where, "a boolean (true or false)", n), false;
            *p = v->get();
          } else if constexpr (std::is_same_v<T, std::string>) {
            auto v = n.as_string();
            if (!v) return type_error(f, where, "a string", n), false;
            *p = v->get();
          } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
            auto arr = n.as_array();
            if (!arr) return type_error(f, where, "an array of strings", n), false;
            std::vector<std::string> out;
            for (std::size_t i = 0; i < arr->size(); ++i) {
              auto s = (*arr)[i].as_string();
              if (!s)
                return type_error(f, where, "an array of strings (element " + std::to_string(i) + ")",
                                  (*arr)[i]),
                       false;
              out.push_back(s->get());
            }
            *p = std::move(out);
          } else if constexpr (std::is_same_v<T, std::array<double, 3>>) {
            auto arr = n.as_array();
            if (!arr || arr->size() != 3) {
              errors_.push_back(f.dotted() + " (" + where +
                                "): expected an array of 3 numbers [x, y, z], got " +
                                (arr ? "an array of " + std::to_string(arr->size()) : type_name(n)));
              return false;
            }
            std::array<double, 3> out{};
            for (std::size_t i = 0; i < 3; ++i) {
              auto v = as_double((*arr)[i]);
              if (!v)
                return type_error(f, where, "a number in component " + std::to_string(i), (*arr)[i]), false;
              out[i] = *v;
            }
            *p = out;
          }
          return true;
        },
        f.ref);
  }

  std::vector<Field>& fields_;
  std::vector<WallSection>& walls_;
  Locations& loc_;
  std::vector<std::string>& errors_;
  std::string origin_;
};

// ---------------------------------------------------------------------------------------------
// Validation

void check_number(const Field& f, double v, const Locations& loc, std::vector<std::string>& errors,
                  const std::string& label) {
  if (!std::isfinite(v))
    errors.push_back(label + " = " + num(v) + at(loc, f.dotted()) +
                     " is not a finite number: " + f.check.describe());
  else if (!f.check.ok(v))
    errors.push_back(label + " = " + num(v) + at(loc, f.dotted()) + " out of range: " + f.check.describe());
}

/// Per-key checks. Returns the dotted names of keys that failed (to avoid follow-up errors).
std::vector<std::string> check_fields(RunConfig& c, const Locations& loc, std::vector<std::string>& errors) {
  std::vector<std::string> bad;
  for (const Field& f : all_fields(c)) {
    const std::size_t before = errors.size();
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, double>) {
            check_number(f, *p, loc, errors, f.dotted());
          } else if constexpr (std::is_same_v<T, std::optional<double>>) {
            if (*p) check_number(f, **p, loc, errors, f.dotted());
          } else if constexpr (std::is_same_v<T, std::optional<std::int64_t>>) {
            if (*p) check_number(f, static_cast<double>(**p), loc, errors, f.dotted());
          } else if constexpr (std::is_same_v<T, std::int64_t> || std::is_same_v<T, int> ||
                               std::is_same_v<T, std::uint64_t>) {
            check_number(f, static_cast<double>(*p), loc, errors, f.dotted());
          } else if constexpr (std::is_same_v<T, std::string>) {
            if (!f.check.ok(*p))
              errors.push_back(f.dotted() + " = " + toml_string(*p) + at(loc, f.dotted()) +
                               " is not allowed: " + f.check.describe() + suggestion(*p, *f.check.one_of));
          } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
            for (const auto& s : *p)
              if (!f.check.ok(s))
                errors.push_back(f.dotted() + " contains " + toml_string(s) + at(loc, f.dotted()) +
                                 ", which is not allowed: " + f.check.describe() +
                                 suggestion(s, *f.check.one_of));
          } else if constexpr (std::is_same_v<T, std::array<double, 3>>) {
            for (double x : *p)
              if (!std::isfinite(x)) {
                errors.push_back(f.dotted() + " = [" + num((*p)[0]) + ", " + num((*p)[1]) + ", " +
                                 num((*p)[2]) + "]" + at(loc, f.dotted()) +
                                 " has a component that is not a finite number");
                break;
              }
          }
        },
        f.ref);
    if (errors.size() != before) bad.push_back(f.dotted());
  }
  return bad;
}

bool contains(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

/// The shared core of resolve_system: appends errors instead of throwing.
std::optional<SystemGeometry> resolve_impl(const RunConfig& c, const Locations& loc,
                                           std::vector<std::string>& errors) {
  const SystemSection& s = c.system;
  SystemGeometry g;
  g.rod_volume = rod_volume(s.length, s.diameter);
  const double vp = g.rod_volume, a = s.aspect;
  auto box = [a](double lx) { return a * lx * lx * lx; };
  const Check rods_range = closed(1, 5e7), phi_range = open(0, 0.74);

  std::string how;  // which inputs fixed lx, for the box-size message
  if (s.rods && s.phi0 && s.lx) {
    const double implied = *s.phi0 * box(*s.lx) / vp;
    const double tol = std::max(1.0, 1e-3 * static_cast<double>(*s.rods));
    if (std::fabs(implied - static_cast<double>(*s.rods)) > tol) {
      errors.push_back(
          "system.rods = " + std::to_string(*s.rods) + at(loc, "system.rods") + ", system.phi0 = " +
          num(*s.phi0) + at(loc, "system.phi0") + " and system.lx = " + num(*s.lx) + at(loc, "system.lx") +
          " are inconsistent: phi0 * aspect * lx^3 / v_p = " + num(std::round(implied * 10) / 10) +
          " rods (v_p = pi d^2 l/4 + pi d^3/6 = " + num(vp) +
          "); give only two of the three, or make them agree to within " + num(tol) + " rods");
      return std::nullopt;
    }
    g.rods = *s.rods;
    g.lx = *s.lx;
  } else {
    // With fewer than two given, fill in defaults so that exactly two are known.
    std::optional<std::int64_t> rods = s.rods;
    std::optional<double> phi0 = s.phi0;
    const int given = int(bool(s.rods)) + int(bool(s.phi0)) + int(bool(s.lx));
    if (given < 2) {
      if (!rods && !s.lx) rods = SystemSection::kDefaultRods;
      if (!phi0 && !(rods && s.lx)) phi0 = SystemSection::kDefaultPhi0;
    }
    if (rods && phi0) {
      g.rods = *rods;
      g.lx = std::cbrt(static_cast<double>(*rods) * vp / (*phi0 * a));
      how = " (derived from rods = " + std::to_string(*rods) + " and phi0 = " + num(*phi0) + ")";
    } else if (rods && s.lx) {
      g.rods = *rods;
      g.lx = *s.lx;
    } else {  // phi0 and lx
      const double n = std::round(*phi0 * box(*s.lx) / vp);
      if (!rods_range.ok(n)) {
        errors.push_back("system.rods derived from phi0 = " + num(*phi0) + at(loc, "system.phi0") +
                         " and lx = " + num(*s.lx) + at(loc, "system.lx") + " is " + num(n) +
                         ", out of range: " + rods_range.describe());
        return std::nullopt;
      }
      g.rods = static_cast<std::int64_t>(n);
      g.lx = *s.lx;
    }
  }
  g.ly = g.lx;
  g.lz = a * g.lx;
  g.phi0 = static_cast<double>(g.rods) * vp / (g.lx * g.ly * g.lz);
  // Keep the user's phi0 when it differs from N v_p / V only by round-off (so 0.35 stays 0.35).
  if (s.phi0 && std::fabs(g.phi0 - *s.phi0) <= 1e-12 * *s.phi0) g.phi0 = *s.phi0;
  if (!phi_range.ok(g.phi0)) {
    errors.push_back("system.phi0 = N v_p / V = " + num(g.phi0) + " (from rods = " + std::to_string(g.rods) +
                     ", lx = " + num(g.lx) + ", aspect = " + num(a) +
                     ") out of range: " + phi_range.describe());
    return std::nullopt;
  }
  const double min_lx = 2.0 * (s.length + s.diameter + c.integration.skin);
  // (The pour makes its own box around the tube, 2 D wide: this one is not simulated.)
  if (g.lx < min_lx && c.prepare.protocol != "pour") {
    const std::string where = s.lx ? at(loc, "system.lx") : how + at(loc, "system.length");
    errors.push_back("system.lx = " + num(g.lx) + where +
                     " is too small: rod too long for the periodic box; the minimum image needs lx >= 2 * "
                     "(length + diameter + integration.skin) = " +
                     num(min_lx) + " (length = " + num(s.length) + ")");
    return std::nullopt;
  }
  return g;
}

/// The [[walls]] tables' cross-key checks; fills in default names and normalises plane normals.
void check_walls(RunConfig& c, const Locations& loc, std::vector<std::string>& errors,
                 const std::vector<std::string>& bad) {
  for (std::size_t k = 0; k < c.walls.size(); ++k) {
    WallSection& w = c.walls[k];
    const std::string s = wall_label(k);
    const auto key = [&](const char* kk) { return s + "." + kk; };
    const auto err = [&](const char* kk, const std::string& value, const std::string& why) {
      errors.push_back(key(kk) + " = " + value + at(loc, key(kk)) + " " + why);
    };
    if (w.name.empty()) w.name = "wall" + std::to_string(k + 1);
    const bool name_ok = std::all_of(w.name.begin(), w.name.end(), [](unsigned char ch) {
      return std::isalnum(ch) || ch == '_' || ch == '-';
    });
    if (!name_ok)
      err("name", toml_string(w.name),
          "is not allowed: use only letters, digits, '_' and '-' (it names thermo.csv columns)");
    for (std::size_t o = 0; o < k; ++o)
      if (c.walls[o].name == w.name)
        err("name", toml_string(w.name),
            "is not allowed: " + wall_label(o) + " has the same name; names must be unique");
    if (w.name == "floor")
      err("name", toml_string(w.name), "is not allowed: the floor is configured in [floor]");
    if (w.type == "plane" || w.type == "rect") {
      auto& n = w.normal;
      const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
      if (!contains(bad, key("normal")) && (len == 0.0 || !std::isfinite(len)))
        err("normal", "[" + num(n[0]) + ", " + num(n[1]) + ", " + num(n[2]) + "]",
            "out of range: must be a non-zero vector");
      else if (!contains(bad, key("normal")) && std::fabs(len - 1.0) > 1e-12)
        for (double& x : n) x /= len;
      if (w.type == "rect" && std::isfinite(len) && len > 0.0) {
        // The first side, made normal to the normal (Gram-Schmidt) and unit.
        auto& e = w.edge;
        const double en = e[0] * n[0] + e[1] * n[1] + e[2] * n[2];
        std::array<double, 3> t{e[0] - en * n[0], e[1] - en * n[1], e[2] - en * n[2]};
        const double tl = std::sqrt(t[0] * t[0] + t[1] * t[1] + t[2] * t[2]);
        if (!(tl > 1e-9 * std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2])))
          err("edge", "[" + num(e[0]) + ", " + num(e[1]) + ", " + num(e[2]) + "]",
              "out of range: must not be parallel to normal (it gives the rectangle's first side)");
        else
          for (int i = 0; i < 3; ++i) e[i] = t[i] / tl;
        for (const char* kk : {"size_u", "size_v"})
          if (!contains(bad, key(kk)) && !((kk[5] == 'u' ? w.size_u : w.size_v) > 0.0))
            err(kk, num(kk[5] == 'u' ? w.size_u : w.size_v), "out of range: must be > 0 for a rect");
      }
    } else if (!contains(bad, key("radius")) && !(w.radius > 0.0)) {
      err("radius", num(w.radius), "out of range: must be > 0 for a " + w.type);
    }
    if (w.type == "cylinder" && w.slope != 0.0)
      err("slope", num(w.slope), "out of range: must be 0 for a cylinder (use type = \"cone\" for a slope)");
    if (w.type == "cone" && !contains(bad, key("slope")) && !contains(bad, key("radius")) && w.radius > 0.0) {
      // R(z) = radius + slope (z - point.z) must stay >= 0 over the heights the cone spans.
      const double z0 = w.point[2];
      if (w.slope > 0.0 && (!w.z_lo || w.radius + w.slope * (*w.z_lo - z0) < 0.0))
        err("z_lo", w.z_lo ? num(*w.z_lo) : "(unset)",
            "out of range: a cone with slope > 0 needs z_lo >= its apex height point.z - radius / slope = " +
                num(z0 - w.radius / w.slope));
      if (w.slope < 0.0 && (!w.z_hi || w.radius + w.slope * (*w.z_hi - z0) < 0.0))
        err("z_hi", w.z_hi ? num(*w.z_hi) : "(unset)",
            "out of range: a cone with slope < 0 needs z_hi <= its apex height point.z - radius / slope = " +
                num(z0 - w.radius / w.slope));
    }
    if ((w.type == "plane" || w.type == "rect") && (w.z_lo || w.z_hi))
      err(w.z_lo ? "z_lo" : "z_hi", num(w.z_lo ? *w.z_lo : *w.z_hi),
          "is not allowed: z_lo and z_hi apply to cylinders and cones (a rect has size_u, size_v)");
    if (w.z_lo && w.z_hi && !(*w.z_lo < *w.z_hi))
      err("z_hi", num(*w.z_hi), "out of range: must be > z_lo = " + num(*w.z_lo));
    if (w.coulomb_rule == "lammps" && !contains(bad, key("kt")) && !(w.kt > 0.0))
      err("kt", num(w.kt),
          "out of range: must be > 0 with coulomb_rule = \"lammps\" (it divides the damping term by k_t)");
    if (!w.move_stage.empty() && !contains(kWallStages, w.move_stage))
      err("move_stage", toml_string(w.move_stage),
          "is not allowed: must be \"\" (never moves) or one of: " + join(kWallStages, ", "));
    else if (!w.move_stage.empty() && !contains(c.run.stages, w.move_stage))
      err("move_stage", toml_string(w.move_stage),
          "is not allowed: it is not among run.stages (" + join(c.run.stages, ", ") + ")");
    if (w.stages.empty())
      err("stages", "[]",
          "is not allowed: list the stages the wall is present in (" + join(kWallStages, ", ") + ")");
  }
}

/// [tube] and the lift stage: a lift needs a tube, and the tube must fit the box and the rods.
void check_tube(const RunConfig& c, const Locations& loc, std::vector<std::string>& errors,
                const std::vector<std::string>& bad) {
  const double D = c.tube.diameter;
  if (c.prepare.protocol == "pour" && !(D > 0.0) && !contains(bad, "tube.diameter"))
    errors.push_back("prepare.protocol = \"pour\"" + at(loc, "prepare.protocol") +
                     " needs a tube: tube.diameter = " + num(D) + " must be > 0");
  if (contains(c.run.stages, "lift") && !(D > 0.0) && !contains(bad, "tube.diameter"))
    errors.push_back("tube.diameter = " + num(D) + at(loc, "tube.diameter") +
                     " out of range: run.stages has lift, which needs a tube (diameter > 0)");
  for (const WallSection& w : c.walls)
    if (D > 0.0 && w.name == "tube")
      errors.push_back(
          "walls: a [[walls]] table is named \"tube\", the name of the tube ([tube]); rename it");
  if (D > 0.0 && !contains(bad, "system.length") && !(D > c.system.length + 2.0 * c.system.diameter))
    errors.push_back(
        "tube.diameter = " + num(D) + at(loc, "tube.diameter") + " out of range: must be > length + 2 d = " +
        num(c.system.length + 2.0 * c.system.diameter) + " (a rod must fit inside, with room to turn)");
}

/// Cross-key checks and resolution. `bad` lists keys that already failed their own check.
void finalize_impl(RunConfig& c, const Locations& loc, std::vector<std::string>& errors,
                   const std::vector<std::string>& bad) {
  const std::string& name = c.run.name;
  const bool name_ok = !name.empty() && std::all_of(name.begin(), name.end(), [](unsigned char ch) {
    return std::isalnum(ch) || ch == '.' || ch == '_' || ch == '-';
  });
  if (!name_ok)
    errors.push_back("run.name = " + toml_string(name) + at(loc, "run.name") +
                     " is not allowed: must be non-empty and use only letters, digits, '.', '_' and '-'");
  if (c.run.stages.empty())
    errors.push_back("run.stages" + at(loc, "run.stages") + " is empty: list at least one of " +
                     join(kStages, ", "));
  if (c.run.seed > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
    errors.push_back("run.seed = " + std::to_string(c.run.seed) + " out of range: must be <= 2^63 - 1");

  if (!contains(bad, "system.diameter") && c.system.diameter != 1.0)
    errors.push_back(
        "system.diameter = " + num(c.system.diameter) + at(loc, "system.diameter") +
        " out of range: must be 1 in this version (d is the length unit; rescale lengths instead)");

  if (!contains(bad, "gravity.direction")) {
    auto& d = c.gravity.direction;
    const double norm = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
    if (norm == 0.0 || !std::isfinite(norm))
      errors.push_back("gravity.direction = [" + num(d[0]) + ", " + num(d[1]) + ", " + num(d[2]) + "]" +
                       at(loc, "gravity.direction") + " out of range: must be a non-zero vector");
    else if (std::fabs(norm - 1.0) > 1e-12)
      for (double& x : d) x /= norm;
  }

  check_walls(c, loc, errors, bad);
  check_tube(c, loc, errors, bad);

  // The lammps rule sets the spring from the damping term divided by k_t.
  for (const auto& [sec, rule, kt] : {std::tuple{"contact", c.contact.coulomb_rule, c.contact.kt},
                                      std::tuple{"floor", c.floor.coulomb_rule, c.floor.kt}}) {
    const std::string s(sec);
    if (rule == "lammps" && !contains(bad, s + ".kt") && !(kt > 0.0))
      errors.push_back(s + ".kt = " + num(kt) + at(loc, s + ".kt") + " out of range: must be > 0 with " + s +
                       ".coulomb_rule = \"lammps\" (it divides the damping term by k_t)");
  }

  for (const auto* sec : {"prepare", "minimize"}) {
    const MinimizeSection& m = std::string(sec) == "prepare" ? c.prepare : c.minimize;
    const std::string s(sec);
    if (!contains(bad, s + ".dt_init") && !contains(bad, s + ".dt_max") && m.dt_max < m.dt_init)
      errors.push_back(s + ".dt_max = " + num(m.dt_max) + at(loc, s + ".dt_max") +
                       " out of range: must be >= " + s + ".dt_init = " + num(m.dt_init));
  }

  // Every duration becomes a step count of integration.dt: it must be at least one step (a shorter
  // interval would silently become one step) and its count must stay exact in the step counter.
  if (!contains(bad, "integration.dt")) {
    const double dt = c.integration.dt;
    std::vector<std::pair<std::string, double>> times{{"settle.t_max", c.settle.t_max},
                                                      {"collapse.t_max", c.collapse.t_max},
                                                      {"dynamics.t_max", c.dynamics.t_max},
                                                      {"lift.t_max", c.lift.t_max},
                                                      {"lift.nout_interval", c.lift.nout_interval},
                                                      {"collapse.nout_interval", c.collapse.nout_interval},
                                                      {"collapse.f_window", c.collapse.f_window},
                                                      {"output.thermo_interval", c.output.thermo_interval},
                                                      {"output.dump_interval", c.output.dump_interval},
                                                      {"output.checkpoint_every", c.output.checkpoint_every},
                                                      {"output.slip_window", c.output.slip_window}};
    for (const auto& [sec, r] : {std::pair<const char*, const RestCriteria*>{"settle", &c.settle.rest},
                                 {"collapse", &c.collapse.rest},
                                 {"lift", &c.lift.rest},
                                 {"dynamics", &c.dynamics.rest}}) {
      const std::string s(sec);
      times.push_back({s + ".rest_window", r->window});
      times.push_back({s + ".check_interval", r->check_interval});
      times.push_back({s + ".plateau_window", r->plateau_window});
    }
    for (const auto& [key, t] : times) {
      if (contains(bad, key) || !(t > 0)) continue;
      const double steps = t / dt;
      std::string m = key;
      m += " = ";
      m += num(t);
      m += at(loc, key);
      m += " out of range: ";
      if (steps < 1.0 - 1e-9) {
        m += "shorter than one step (integration.dt = ";
        m += num(dt);
        m += "); must be 0 or >= integration.dt";
        errors.push_back(m);
      } else if (!(steps <= kMaxSteps)) {
        m += num(steps);
        m += " steps of integration.dt = ";
        m += num(dt);
        m += " do not fit the step counter; must be <= ";
        m += num(kMaxSteps * dt);
        m += " (2^53 steps)";
        errors.push_back(m);
      }
    }
  }

  // Derived where they are made: the rod's moments of inertia and the inverses the integrator
  // divides by must be normal finite numbers.
  if (!contains(bad, "system.mass") && !contains(bad, "system.length")) {
    const RodShape s = RodShape::uniform(1.0, c.system.length, c.system.mass);
    const double derived[] = {s.inertia_perp, s.inertia_axial, 1.0 / s.mass, 1.0 / s.inertia_perp,
                              1.0 / s.inertia_axial};
    if (!std::all_of(std::begin(derived), std::end(derived), [](double x) { return std::isnormal(x); }))
      errors.push_back("system.mass = " + num(c.system.mass) + at(loc, "system.mass") +
                       " out of range: the rod's moments of inertia (" + num(s.inertia_perp) + ", " +
                       num(s.inertia_axial) + " m d^2) or their inverses are not normal finite numbers");
  }

  const char* system_keys[] = {"system.rods",   "system.phi0",     "system.lx",       "system.aspect",
                               "system.length", "system.diameter", "integration.skin"};
  const bool system_ok = std::none_of(std::begin(system_keys), std::end(system_keys),
                                      [&](const char* k) { return contains(bad, k); }) &&
                         c.system.diameter == 1.0;
  if (system_ok) {
    if (auto g = resolve_impl(c, loc, errors)) {
      // The column's weight N m g (the floor's load, settle's floor_force_over_weight).
      const double weight = static_cast<double>(g->rods) * c.system.mass * c.gravity.g;
      if (!contains(bad, "gravity.g") && !contains(bad, "system.mass") && !std::isfinite(weight)) {
        std::string m = "gravity.g = ";
        m += num(c.gravity.g);
        m += at(loc, "gravity.g");
        m += " out of range: the column's weight N m g = ";
        m += num(weight);
        m += " is not a finite number (N = ";
        m += std::to_string(g->rods);
        m += ", system.mass = ";
        m += num(c.system.mass);
        m += ")";
        errors.push_back(m);
      }
      c.system.rods = g->rods;
      c.system.phi0 = g->phi0;
      c.system.lx = g->lx;
      if (c.tube.diameter > g->lx && c.prepare.protocol != "pour" && !contains(bad, "tube.diameter"))
        errors.push_back("tube.diameter = " + num(c.tube.diameter) + at(loc, "tube.diameter") +
                         " out of range: must be <= system.lx = " + num(g->lx) +
                         " (the tube is carved out of the prepared box)");
      // The compress protocol's RSA start: the random contact equation at start_contacts, never
      // above phi0 (then the compression has nothing to do and only minimises), nor above
      // kRsaPhiMax (near-spheres: RSA saturates at 0.38).
      if (!c.prepare.phi_start && !contains(bad, "prepare.start_contacts")) {
        const RodShape shape = RodShape::uniform(1.0, c.system.length, 1.0);
        c.prepare.phi_start =
            std::min({g->phi0, random_contact_phi(shape, c.prepare.start_contacts), kRsaPhiMax});
      } else if (c.prepare.phi_start && !contains(bad, "prepare.phi_start") && c.prepare.protocol != "pour" &&
                 *c.prepare.phi_start > g->phi0) {
        errors.push_back("prepare.phi_start = " + num(*c.prepare.phi_start) + at(loc, "prepare.phi_start") +
                         " out of range: must be <= system.phi0 = " + num(g->phi0) +
                         " (the compress protocol starts dilute and compresses to phi0)");
      }
    }
  }
}

RunConfig finalize_with(RunConfig c, const Locations& loc, std::vector<std::string>& errors) {
  const auto bad = check_fields(c, loc, errors);
  finalize_impl(c, loc, errors, bad);
  return c;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Public API

ConfigError::ConfigError(const std::string& source, std::vector<std::string> errors)
    : std::runtime_error([&] {
        std::string msg = std::to_string(errors.size()) + " configuration error" +
                          (errors.size() == 1 ? "" : "s") + " in " + source + ":";
        for (const auto& e : errors) msg += "\n  " + e;
        return msg;
      }()),
      errors_(std::move(errors)) {}

const std::vector<std::string>& allowed_stages() { return kStages; }

double rod_volume(double length, double diameter) {
  return std::numbers::pi * diameter * diameter * length / 4.0 +
         std::numbers::pi * diameter * diameter * diameter / 6.0;
}

SystemGeometry resolve_system(const RunConfig& cfg) {
  std::vector<std::string> errors;
  RunConfig c = cfg;
  const auto bad = check_fields(c, {}, errors);
  if (errors.empty()) {
    if (c.system.diameter != 1.0)
      errors.push_back("system.diameter = " + num(c.system.diameter) +
                       " out of range: must be 1 in this version");
    else if (auto g = resolve_impl(c, {}, errors))
      return *g;
  }
  throw ConfigError("[system]", errors);
}

RunConfig finalize_config(RunConfig cfg) {
  std::vector<std::string> errors;
  RunConfig out = finalize_with(std::move(cfg), {}, errors);
  if (!errors.empty()) throw ConfigError("the run configuration", errors);
  return out;
}

RunConfig parse_config_string(std::string_view text, std::string_view source_name,
                              const std::vector<std::string>& overrides) {
  const std::string source(source_name);
  std::vector<std::string> errors;
  std::vector<toml::table> docs;
  std::vector<std::string> origins;
  auto parse_one = [&](std::string_view doc, const std::string& src, const std::string& origin) {
    try {
      docs.push_back(toml::parse(doc, src));
      origins.push_back(origin);
    } catch (const toml::parse_error& e) {
      const auto& b = e.source().begin;
      errors.push_back(src + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) +
                       ": TOML syntax error: " + std::string(e.description()));
    }
  };
  parse_one(text, source, "");
  for (std::size_t i = 0; i < overrides.size(); ++i)
    parse_one(overrides[i], "override '" + overrides[i] + "'", "override '" + overrides[i] + "'");
  if (!errors.empty()) throw ConfigError(source, errors);

  RunConfig cfg;
  Locations loc;
  {
    std::vector<Field> fs = fields(cfg);
    Reader reader(fs, cfg.walls, loc, errors);
    for (std::size_t i = 0; i < docs.size(); ++i) reader.read(docs[i], origins[i]);
  }
  RunConfig out = finalize_with(std::move(cfg), loc, errors);
  if (!errors.empty()) throw ConfigError(source, errors);
  return out;
}

RunConfig parse_config_file(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ConfigError(path, {"'" + path + "' is a directory, not a configuration file"});
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, {"cannot open configuration file '" + path + "'"});
  std::ostringstream ss;
  ss << in.rdbuf();
  return parse_config_string(ss.str(), path, overrides);
}

std::vector<std::string> config_warnings(const RunConfig& cfg) {
  std::vector<std::string> w;
  try {
    const RunConfig c = finalize_config(cfg);
    const SystemGeometry g = resolve_system(c);
    if (c.system.from.empty() && g.lx < 3.0 * c.system.length && !(c.tube.diameter > 0.0))
      w.push_back("system.lx = " + num(g.lx) + " is below 3 * length = " + num(3.0 * c.system.length) +
                  "; the paper uses L_x > 3 l, so expect finite-size effects");
    const auto& st = c.run.stages;
    const bool integrates = contains(st, "settle") || contains(st, "collapse");
    if (integrates && !c.floor.enabled)
      w.push_back("floor.enabled = false while running settle/collapse: the rods will fall forever");
    if (integrates && c.gravity.g == 0.0) w.push_back("gravity.g = 0 while running settle/collapse");
    auto pos = [&](const char* s) { return std::find(st.begin(), st.end(), s) - st.begin(); };
    if (contains(st, "collapse") && contains(st, "settle") && pos("collapse") < pos("settle"))
      w.push_back("run.stages runs collapse before settle");
    if (contains(st, "collapse") && !contains(st, "settle") && c.system.from.empty())
      w.push_back("run.stages has collapse but no settle and no system.from: the column is not settled");
    if (c.integration.allow_large_dt)
      w.push_back("integration.allow_large_dt = true: the engine's time-step stability check is overridden");
    if (c.system.from.empty() && contains(st, "prepare")) {
      const double pj = measured_jamming_phi(c.prepare.protocol, c.system.length);
      if (std::isfinite(pj) && g.phi0 > pj)
        w.push_back("system.phi0 = " + num3(g.phi0, 4) + " is above the measured jamming density " +
                    num3(pj) + " of prepare.protocol = \"" + c.prepare.protocol +
                    "\" for l = " + num(c.system.length) +
                    " (docs/validation.md, \"Preparation and jamming\"): the prepared packing will keep "
                    "overlaps (removed as much as possible, as in the paper)");
    }
  } catch (const ConfigError&) {
    // An invalid config has errors, not warnings.
  }
  return w;
}

std::string to_toml(const RunConfig& cfg) {
  RunConfig c = finalize_config(cfg);
  std::ostringstream os;
  os << "# rodpile run configuration (fully resolved: every key, defaults filled in).\n"
     << "# Units: d = 1, k_n = 1, m = 1, tau = sqrt(m/k_n). See docs/config.md.\n";
  std::string section;
  const auto write_field = [&os](const Field& f) {
    std::string value;
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, double>) {
            value = toml_float(*p);
          } else if constexpr (std::is_same_v<T, std::optional<double>>) {
            if (*p) value = toml_float(**p);
          } else if constexpr (std::is_same_v<T, std::optional<std::int64_t>>) {
            if (*p) value = std::to_string(**p);
          } else if constexpr (std::is_same_v<T, bool>) {
            value = *p ? "true" : "false";
          } else if constexpr (std::is_same_v<T, std::string>) {
            value = toml_string(*p);
          } else if constexpr (std::is_same_v<T, std::vector<std::string>>) {
            std::vector<std::string> q;
            for (const auto& s : *p) q.push_back(toml_string(s));
            value = "[" + join(q, ", ") + "]";
          } else if constexpr (std::is_same_v<T, std::array<double, 3>>) {
            value = "[";  // += rather than a chain of +: GCC 12 warns falsely (-Wrestrict) on the chain
            for (int k = 0; k < 3; ++k) {
              if (k) value += ", ";
              value += toml_float((*p)[k]);
            }
            value += "]";
          } else {
            value = std::to_string(*p);
          }
        },
        f.ref);
    std::string line = value.empty() ? "# " + f.key + " (unset)" : f.key + " = " + value;
    if (!f.unit.empty() && f.unit != "-")
      line += std::string(line.size() < 36 ? 36 - line.size() : 1, ' ') + "# " + f.unit;
    os << line << "\n";
  };
  for (const Field& f : fields(c)) {
    if (f.section != section) {
      section = f.section;
      os << "\n[" << section << "]\n";
    }
    write_field(f);
  }
  for (std::size_t k = 0; k < c.walls.size(); ++k) {
    os << "\n[[walls]]\n";
    for (const Field& f : wall_fields(c.walls[k], wall_label(k))) write_field(f);
  }
  return os.str();
}

std::vector<ConfigChange> config_diff(const RunConfig& a, const RunConfig& b) {
  RunConfig ca = a, cb = b;
  const std::vector<Field> fa = fields(ca), fb = fields(cb);
  const nlohmann::json ja = to_json(a), jb = to_json(b);
  std::vector<ConfigChange> out;
  for (std::size_t i = 0; i < fa.size(); ++i) {
    const nlohmann::json& x = ja[fa[i].section][fa[i].key];
    const nlohmann::json& y = jb[fb[i].section][fb[i].key];
    if (x != y) out.push_back({fa[i].dotted(), x.dump(), y.dump()});
  }
  if (ja["walls"] != jb["walls"]) out.push_back({"walls", ja["walls"].dump(), jb["walls"].dump()});
  return out;
}

nlohmann::json to_json(const RunConfig& cfg) {
  RunConfig c = cfg;
  nlohmann::json j = nlohmann::json::object();
  const auto put = [](nlohmann::json& slot, const Field& f) {
    std::visit(
        [&](auto* p) {
          using T = std::remove_pointer_t<decltype(p)>;
          if constexpr (std::is_same_v<T, std::optional<double>> ||
                        std::is_same_v<T, std::optional<std::int64_t>>) {
            slot = *p ? nlohmann::json(**p) : nlohmann::json(nullptr);
          } else {
            slot = *p;
          }
        },
        f.ref);
  };
  for (const Field& f : fields(c)) put(j[f.section][f.key], f);
  j["walls"] = nlohmann::json::array();
  for (std::size_t k = 0; k < c.walls.size(); ++k) {
    nlohmann::json w = nlohmann::json::object();
    for (const Field& f : wall_fields(c.walls[k], wall_label(k))) put(w[f.key], f);
    j["walls"].push_back(w);
  }
  try {
    const SystemGeometry g = resolve_system(c);
    j["derived"] = {{"rods", g.rods}, {"phi0", g.phi0}, {"lx", g.lx},
                    {"ly", g.ly},     {"lz", g.lz},     {"rod_volume", g.rod_volume}};
  } catch (const ConfigError&) {
    j["derived"] = nullptr;
  }
  return j;
}

std::vector<std::string> config_keys() {
  RunConfig c;
  std::vector<std::string> out;
  for (const Field& f : fields(c)) out.push_back(f.dotted());
  WallSection w;
  for (const Field& f : wall_fields(w, "walls")) out.push_back(f.dotted());
  return out;
}

RunConfig default_job() {
  // The reduced column collapse: tune the numbers here (and only here).
  RunConfig c;
  c.run.name = "default_job";
  c.run.seed = 1;
  c.system.length = 10.0;  // l = 10: the paper's shortest rods with a sharp collapse (Fig. 10)
  c.system.aspect = 1.0;   // a = 1, as in the paper's f(mu) scan
  c.system.rods = 1400;    // lx = cbrt(N v_p / (phi0 a)) = 30.8 > 3 l
  // Just below the compress protocol's phi_J(l = 10) = 0.40-0.41 (docs/validation.md): the paper's
  // 0.41-0.42 lie at or above it; 0.40 is prepared without overlaps (13600 FIRE steps).
  c.system.phi0 = 0.40;
  c.contact.mu = 0.1;
  c.settle.t_max = 1500.0;    // free fall from the top of a 31 d column takes ~250 tau at g = 1e-3
  c.collapse.t_max = 1500.0;  // the paper: an l = 10, mu = 0.1 collapse is over by t ~ 1000
  c.collapse.until_rest = true;
  c.output.dump_interval = 100.0;
  return finalize_config(c);
}

}  // namespace rodpile
