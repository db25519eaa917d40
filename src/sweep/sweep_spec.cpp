// Sweep file reader, range expansion, point ids and per-point validation.
#include "sweep/sweep_spec.hpp"

#include <sched.h>
#include <toml++/toml.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace rodpile::sweep {

namespace {

/// Shortest text that reads back to the same double.
std::string shortest(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

/// Round to `digits` significant digits (exactly representable results stay unchanged).
double round_sig(double v, int digits) {
  if (v == 0 || !std::isfinite(v)) return v;
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*e", std::max(0, digits - 1), v);
  return std::strtod(buf, nullptr);
}

/// Keep [A-Za-z0-9.-] (the run.name alphabet without '_', which separates id fields).
std::string id_safe(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '+') continue;  // 1e+20 -> 1e20
    const bool ok =
        (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '.' || c == '-';
    out += ok ? c : '-';
  }
  return out.empty() ? std::string("empty") : out;
}

std::string toml_quote(const std::string& s) {
  std::string out = "\"";
  for (unsigned char ch : s) {
    if (ch == '"' || ch == '\\') {
      out += '\\';
      out += static_cast<char>(ch);
    } else if (ch < 0x20 || ch == 0x7f) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", ch);
      out += b;
    } else {
      out += static_cast<char>(ch);
    }
  }
  return out + "\"";
}

std::size_t edit_distance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> prev(b.size() + 1), cur(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) prev[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    cur[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j)
      cur[j] = std::min({prev[j] + 1, cur[j - 1] + 1, prev[j - 1] + (a[i - 1] == b[j - 1] ? 0 : 1)});
    std::swap(prev, cur);
  }
  return prev[b.size()];
}

std::string at_line(const toml::node& n) {
  const auto& b = n.source().begin;
  return b.line ? " (line " + std::to_string(b.line) + ")" : std::string();
}

std::string join(const std::vector<std::string>& v, const std::string& sep) {
  std::string out;
  for (std::size_t i = 0; i < v.size(); ++i) out += (i ? sep : "") + v[i];
  return out;
}

const std::set<std::string>& range_words() {
  static const std::set<std::string> w{"start", "stop", "step", "count", "num", "scale", "digits"};
  return w;
}

bool is_range_table(const toml::table& t) {
  if (t.empty()) return false;
  for (const auto& [k, v] : t)
    if (!range_words().count(std::string(k.str()))) return false;
  return true;
}

/// A scalar or array node as a Value; false (with an error) for anything else.
bool node_value(const std::string& key, const toml::node& n, Value& out, std::vector<std::string>& errors) {
  if (auto i = n.as_integer()) {
    out = value_int(i->get());
    return true;
  }
  if (auto d = n.as_floating_point()) {
    if (!std::isfinite(d->get())) {
      errors.push_back(key + at_line(n) + ": NaN and infinity are not allowed");
      return false;
    }
    out = value_double(d->get());
    return true;
  }
  if (auto b = n.as_boolean()) {
    out = value_bool(b->get());
    return true;
  }
  if (auto s = n.as_string()) {
    out = value_string(s->get());
    return true;
  }
  if (auto a = n.as_array()) {
    Value v;
    std::vector<std::string> lits, ids;
    v.json = nlohmann::json::array();
    for (const auto& e : *a) {
      Value ev;
      if (e.is_array() || !node_value(key, e, ev, errors)) {
        if (e.is_array()) errors.push_back(key + at_line(e) + ": nested arrays are not supported as values");
        return false;
      }
      lits.push_back(ev.toml);
      ids.push_back(ev.id);
      v.json.push_back(ev.json);
    }
    v.toml = "[" + join(lits, ", ") + "]";
    v.id = ids.empty() ? "none" : join(ids, "x");
    out = v;
    return true;
  }
  errors.push_back(key + at_line(n) + ": expected a number, string, bool or array, got " +
                   (n.is_table() ? std::string("a table") : std::string("a date/time")));
  return false;
}

/// Flatten nested tables into dotted keys: {contact = {mu = [..]}} -> ("contact.mu", [..]).
/// A table made only of range words is a leaf (a range), when `ranges` is set.
void flatten(const toml::table& t, const std::string& prefix, bool ranges,
             std::vector<std::pair<std::string, const toml::node*>>& out) {
  for (const auto& [k, v] : t) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const auto* sub = v.as_table(); sub && !(ranges && is_range_table(*sub)))
      flatten(*sub, key, ranges, out);
    else
      out.emplace_back(key, &v);
  }
}

/// Check a varied key against the config schema; appends a "did you mean" error when unknown.
bool check_key(const std::string& key, const toml::node& n, const std::string& where,
               std::vector<std::string>& errors) {
  static const std::vector<std::string> keys = config_keys();
  if (std::find(keys.begin(), keys.end(), key) != keys.end()) return true;
  std::string best;
  std::size_t bd = 4;
  for (const auto& k : keys) {
    const std::size_t d = edit_distance(key, k);
    if (d < bd) {
      bd = d;
      best = k;
    }
  }
  errors.push_back("unknown key '" + key + "' in " + where + at_line(n) +
                   (best.empty() ? std::string("") : " (did you mean '" + best + "'?)") +
                   "; any key of docs/config.md is allowed, written section.key");
  return false;
}

std::vector<Value> parse_range(const std::string& key, const toml::table& t,
                               std::vector<std::string>& errors) {
  Range r;
  bool start_int = false, step_int = true;
  auto number = [&](const char* w, bool& is_int) -> std::optional<double> {
    const toml::node* n = t.get(w);
    if (!n) return std::nullopt;
    if (auto i = n->as_integer()) {
      is_int = true;
      return static_cast<double>(i->get());
    }
    if (auto d = n->as_floating_point()) {
      is_int = false;
      if (std::isfinite(d->get())) return d->get();
    }
    errors.push_back(key + "." + w + at_line(*n) + ": expected a finite number");
    return std::nullopt;
  };
  auto integer = [&](const char* w) -> std::optional<std::int64_t> {
    const toml::node* n = t.get(w);
    if (!n) return std::nullopt;
    if (auto i = n->as_integer()) return i->get();
    errors.push_back(key + "." + w + at_line(*n) + ": expected an integer");
    return std::nullopt;
  };
  bool dummy = false;
  r.start = number("start", start_int);
  r.stop = number("stop", dummy);
  r.step = number("step", step_int);
  r.count = integer("count");
  r.num = integer("num");
  if (const toml::node* n = t.get("scale")) {
    if (auto s = n->as_string())
      r.scale = s->get();
    else
      errors.push_back(key + ".scale" + at_line(*n) + ": expected \"linear\" or \"log\"");
  }
  if (auto d = integer("digits")) r.digits = static_cast<int>(*d);
  r.integer = start_int && step_int && !r.num;
  return range_values(key, r, errors);
}

}  // namespace

// ---------------------------------------------------------------------------------------------

Value value_int(std::int64_t v) { return Value{std::to_string(v), id_safe(std::to_string(v)), v}; }

Value value_double(double v) {
  std::string lit = shortest(v);
  if (lit.find_first_of(".eni") == std::string::npos) lit += ".0";
  return Value{lit, id_safe(shortest(v)), v};
}

Value value_bool(bool v) { return Value{v ? "true" : "false", v ? "true" : "false", v}; }

Value value_string(const std::string& v) { return Value{toml_quote(v), id_safe(v), v}; }

Interp parse_interp(const std::string& s) {
  if (s == "auto") return Interp::Auto;
  if (s == "linear") return Interp::Linear;
  if (s == "log") return Interp::Log;
  throw std::invalid_argument("interp '" + s + "': must be auto, linear or log");
}

std::string interp_name(Interp i) {
  switch (i) {
    case Interp::Linear:
      return "linear";
    case Interp::Log:
      return "log";
    default:
      return "auto";
  }
}

std::vector<Value> range_values(const std::string& key, const Range& r, std::vector<std::string>& errors) {
  std::vector<Value> out;
  const std::size_t e0 = errors.size();
  auto fail = [&](const std::string& m) { errors.push_back("range for " + key + ": " + m); };
  if (!r.start) fail("needs start");
  if (r.scale != "linear" && r.scale != "log")
    fail("scale must be \"linear\" or \"log\", got \"" + r.scale + "\"");
  if (r.digits < 1 || r.digits > 17) fail("digits must be in 1 .. 17");
  const bool has_num = r.num.has_value(), has_count = r.count.has_value();
  if (has_num && (has_count || r.step)) fail("give either num (with stop) or step/count, not both");
  if (has_num && !r.stop) fail("num needs stop");
  if (!has_num && r.scale == "log") fail("scale = \"log\" needs num (and stop)");
  if (!has_num && !has_count && !(r.stop && r.step))
    fail("give {start, count[, step]}, {start, stop, step} or {start, stop, num}");
  if (has_num && (*r.num < 1 || *r.num > 100000)) fail("num must be in 1 .. 100000");
  if (has_count && (*r.count < 1 || *r.count > 100000)) fail("count must be in 1 .. 100000");
  if (r.step && *r.step == 0) fail("step must not be 0");
  if (errors.size() != e0) return out;
  const double a = *r.start;
  auto push = [&](double v) {
    if (r.integer)
      out.push_back(value_int(static_cast<std::int64_t>(std::llround(v))));
    else
      out.push_back(value_double(v));
  };
  if (has_num) {
    const double b = *r.stop;
    const std::int64_t n = *r.num;
    if (r.scale == "log" && (a <= 0 || b <= 0)) {
      fail("scale = \"log\" needs start > 0 and stop > 0");
      return out;
    }
    for (std::int64_t i = 0; i < n; ++i) {
      const double t = n == 1 ? 0.0 : static_cast<double>(i) / static_cast<double>(n - 1);
      const double v =
          r.scale == "log" ? std::exp(std::log(a) + t * (std::log(b) - std::log(a))) : a + t * (b - a);
      push(round_sig(i == 0 ? a : (i == n - 1 ? b : v), r.digits));
    }
    return out;
  }
  const double step = r.step ? *r.step : 1.0;
  if (has_count) {
    for (std::int64_t i = 0; i < *r.count; ++i) push(round_sig(a + static_cast<double>(i) * step, 12));
    return out;
  }
  const double b = *r.stop;
  if ((b - a) / step < -1e-9) {
    fail("stop is not reachable from start with this step");
    return out;
  }
  const auto n = static_cast<std::int64_t>(std::floor((b - a) / step + 1e-9)) + 1;
  if (n > 100000) {
    fail("more than 100000 values");
    return out;
  }
  for (std::int64_t i = 0; i < n; ++i) push(round_sig(a + static_cast<double>(i) * step, 12));
  return out;
}

std::string key_abbrev(const std::string& key) {
  static const std::map<std::string, std::string> ab{
      {"system.length", "l"},      {"contact.mu", "mu"},     {"system.phi0", "phi"},
      {"run.seed", "seed"},        {"system.rods", "N"},     {"system.aspect", "a"},
      {"system.lx", "lx"},         {"floor.mu", "muw"},      {"contact.gamma", "gamma"},
      {"contact.cn", "cn"},        {"contact.ct", "ct"},     {"contact.kt", "kt"},
      {"gravity.g", "g"},          {"integration.dt", "dt"}, {"settle.t_max", "tset"},
      {"collapse.t_max", "tcol"},  {"floor.cn", "floorcn"},  {"system.mass", "m"},
      {"integration.skin", "skin"}};
  if (auto it = ab.find(key); it != ab.end()) return it->second;
  std::string s;
  for (char c : key) {
    if (c == '_') continue;
    s += c == '.' ? '-' : c;
  }
  return s;
}

std::vector<std::string> key_order(std::vector<std::string> keys) {
  static const std::vector<std::string> first{"system.length", "contact.mu", "system.phi0", "system.rods",
                                              "system.aspect"};
  auto rank = [&](const std::string& k) -> int {
    if (k == "run.seed") return 1000;
    const auto it = std::find(first.begin(), first.end(), k);
    return it == first.end() ? 100 : static_cast<int>(it - first.begin());
  };
  std::sort(keys.begin(), keys.end(), [&](const std::string& x, const std::string& y) {
    const int rx = rank(x), ry = rank(y);
    return rx != ry ? rx < ry : x < y;
  });
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  return keys;
}

std::string point_id(const std::vector<Param>& params) {
  std::vector<std::string> keys;
  for (const auto& p : params) keys.push_back(p.first);
  std::vector<std::string> parts;
  for (const auto& k : key_order(keys))
    for (const auto& p : params)
      if (p.first == k) {
        parts.push_back(key_abbrev(k) + p.second.id);
        break;
      }
  return parts.empty() ? std::string("base") : join(parts, "_");
}

/// Most points one sweep may have: each is a run (the paper's phase diagram is about 100), and the
/// points are validated one by one (10^4 in about 0.4 s).
constexpr double kMaxPoints = 10000;

std::vector<std::vector<Param>> expand_product(
    const std::vector<std::pair<std::string, std::vector<Value>>>& axes) {
  std::vector<std::vector<Param>> out{{}};
  for (const auto& [key, values] : axes) {
    std::vector<std::vector<Param>> next;
    for (const auto& partial : out)
      for (const auto& v : values) {
        auto p = partial;
        p.emplace_back(key, v);
        next.push_back(std::move(p));
      }
    out = std::move(next);
  }
  return out;
}

int available_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof set, &set) == 0) return std::max(1, CPU_COUNT(&set));
  return 1;
}

std::pair<int, int> resolve_parallelism(int jobs, int threads, int cores, std::size_t points) {
  cores = std::max(1, cores);
  const int np = static_cast<int>(std::max<std::size_t>(1, std::min<std::size_t>(points, 1 << 20)));
  if (jobs <= 0 && threads <= 0) {
    jobs = std::min(cores, np);
    threads = std::max(1, cores / jobs);
  } else if (jobs <= 0) {
    jobs = std::max(1, std::min(np, cores / threads));
  } else if (threads <= 0) {
    threads = std::max(1, cores / jobs);
  }
  return {std::max(1, std::min(jobs, np)), threads};
}

std::string describe(const std::vector<Param>& params) {
  std::vector<std::string> s;
  for (const auto& [k, v] : params) s.push_back(k + " = " + v.toml);
  return join(s, ", ");
}

// ---------------------------------------------------------------------------------------------

SweepSpec parse_sweep_string(std::string_view text, const std::string& source, const std::string& base_dir) {
  SweepSpec spec;
  spec.source = source;
  std::vector<std::string> errors;
  toml::table root;
  try {
    root = toml::parse(text, source);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw ConfigError(source, {source + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) +
                               ": TOML syntax error: " + std::string(e.description())});
  }
  auto unknown = [&](const toml::table& t, const std::string& where,
                     const std::vector<std::string>& allowed) {
    for (const auto& [k, v] : t)
      if (std::find(allowed.begin(), allowed.end(), std::string(k.str())) == allowed.end())
        errors.push_back("unknown key '" + std::string(k.str()) + "' in " + where + at_line(v) +
                         "; allowed: " + join(allowed, ", "));
  };
  unknown(root, "the sweep file", {"base", "sweep", "execution"});

  // ---- base
  if (const toml::node* b = root.get("base")) {
    if (auto s = b->as_string()) {
      fs::path p(s->get());
      if (p.is_relative()) p = fs::path(base_dir) / p;
      spec.base_source = p.lexically_normal().string();
      std::ifstream in(spec.base_source, std::ios::binary);
      if (!in) {
        errors.push_back("base = \"" + s->get() + "\"" + at_line(*b) + ": cannot open '" + spec.base_source +
                         "' (relative paths are taken relative to the sweep file)");
      } else {
        std::ostringstream ss;
        ss << in.rdbuf();
        spec.base_toml = ss.str();
      }
    } else if (auto t = b->as_table()) {
      std::ostringstream ss;
      ss << toml::toml_formatter{*t};
      spec.base_toml = ss.str() + "\n";
      spec.base_source = source + " [base]";
    } else {
      errors.push_back("base" + at_line(*b) + ": expected a file name or a [base] table");
    }
  } else {
    errors.push_back("missing base: give base = \"run.toml\" (relative to the sweep file) or a [base] table");
  }

  // ---- [sweep]
  std::vector<std::pair<std::string, std::vector<Value>>> axes;
  std::vector<std::vector<Param>> fixed_points;
  bool has_points = false;
  const toml::table* sw = root["sweep"].as_table();
  if (!sw) {
    errors.push_back("missing [sweep] table (with mode and [sweep.vary] or [[sweep.points]])");
  } else {
    unknown(*sw, "[sweep]", {"mode", "name", "vary", "points"});
    if (const toml::node* n = sw->get("name")) {
      if (auto s = n->as_string(); s && !s->get().empty())
        spec.name = s->get();
      else
        errors.push_back("sweep.name" + at_line(*n) + ": expected a non-empty string");
    }
    has_points = sw->get("points") != nullptr;
    spec.mode = has_points ? "points" : "product";
    if (const toml::node* n = sw->get("mode")) {
      auto s = n->as_string();
      if (s && (s->get() == "product" || s->get() == "points"))
        spec.mode = s->get();
      else
        errors.push_back("sweep.mode" + at_line(*n) + ": must be \"product\" or \"points\"");
    }
    if (const toml::node* n = sw->get("vary")) {
      if (const auto* vt = n->as_table()) {
        std::vector<std::pair<std::string, const toml::node*>> flat;
        flatten(*vt, "", true, flat);
        for (const auto& [key, node] : flat) {
          if (!check_key(key, *node, "[sweep.vary]", errors)) continue;
          std::vector<Value> vals;
          if (const auto* rt = node->as_table()) {
            vals = parse_range(key, *rt, errors);
          } else if (const auto* arr = node->as_array()) {
            if (arr->empty()) errors.push_back("sweep.vary." + key + at_line(*node) + ": empty list");
            for (const auto& e : *arr) {
              Value v;
              if (node_value(key, e, v, errors)) vals.push_back(v);
            }
          } else {
            Value v;
            if (node_value(key, *node, v, errors)) vals.push_back(v);
          }
          std::set<std::string> seen_values;  // a set: a range may hold 10^5 values
          for (const Value& v : vals)
            if (!seen_values.insert(v.toml).second)
              errors.push_back("sweep.vary." + key + at_line(*node) + ": value " + v.toml +
                               " is listed twice");
          axes.emplace_back(key, std::move(vals));
        }
      } else {
        errors.push_back("sweep.vary" + at_line(*n) +
                         ": expected a table of key = [values] or key = {range}");
      }
    }
    if (const toml::node* n = sw->get("points")) {
      const auto* arr = n->as_array();
      if (!arr || arr->empty())
        errors.push_back("sweep.points" + at_line(*n) + ": expected [[sweep.points]] tables");
      if (arr)
        for (std::size_t i = 0; i < arr->size(); ++i) {
          const auto* pt = (*arr)[i].as_table();
          if (!pt) {
            errors.push_back("sweep.points[" + std::to_string(i) + "]: expected a table of key = value");
            continue;
          }
          std::vector<std::pair<std::string, const toml::node*>> flat;
          flatten(*pt, "", false, flat);
          std::vector<Param> ps;
          for (const auto& [key, node] : flat) {
            if (!check_key(key, *node, "sweep.points[" + std::to_string(i) + "]", errors)) continue;
            Value v;
            if (node_value(key, *node, v, errors)) ps.emplace_back(key, v);
          }
          if (ps.empty()) errors.push_back("sweep.points[" + std::to_string(i) + "] sets no key");
          fixed_points.push_back(std::move(ps));
        }
    }
    if (spec.mode == "product") {
      if (has_points)
        errors.push_back(
            "sweep.mode = \"product\" takes [sweep.vary] only; use mode = \"points\" for [[sweep.points]]");
      if (axes.empty() && !sw->get("vary"))
        errors.push_back("sweep.mode = \"product\" needs a [sweep.vary] table");
    } else {
      if (!has_points) errors.push_back("sweep.mode = \"points\" needs [[sweep.points]] tables");
      std::set<std::string> vk;
      for (const auto& a : axes) vk.insert(a.first);
      std::set<std::string> reported;
      for (const auto& p : fixed_points)
        for (const auto& [k, v] : p)
          if (vk.count(k) && reported.insert(k).second)
            errors.push_back("key '" + k + "' is set both in [[sweep.points]] and in [sweep.vary]");
    }
  }
  if (spec.name.empty()) spec.name = source == "<string>" ? "sweep" : fs::path(source).stem().string();
  {
    std::string n;
    for (char c : spec.name)
      n += (std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_') ? c : '-';
    spec.name = n;
  }

  // ---- [execution]
  if (const toml::node* n = root.get("execution")) {
    if (const auto* ex = n->as_table()) {
      unknown(*ex, "[execution]", {"jobs", "threads_per_job", "out", "threshold", "interp"});
      auto int_key = [&](const char* k, int& dst) {
        if (const toml::node* v = ex->get(k)) {
          auto i = v->as_integer();
          if (i && i->get() >= 0 && i->get() <= 4096)
            dst = static_cast<int>(i->get());
          else
            errors.push_back(std::string("execution.") + k + at_line(*v) +
                             ": expected an integer in 0 .. 4096 (0 = choose)");
        }
      };
      int_key("jobs", spec.exec.jobs);
      int_key("threads_per_job", spec.exec.threads_per_job);
      if (const toml::node* v = ex->get("out")) {
        if (auto s = v->as_string(); s && !s->get().empty())
          spec.exec.out = s->get();
        else
          errors.push_back("execution.out" + at_line(*v) + ": expected a non-empty directory name");
      }
      if (const toml::node* v = ex->get("threshold")) {
        const auto d = v->value<double>();
        if (d && *d > 0 && *d < 1)
          spec.exec.threshold = *d;
        else
          errors.push_back("execution.threshold" + at_line(*v) + ": expected a number in (0, 1)");
      }
      if (const toml::node* v = ex->get("interp")) {
        auto s = v->as_string();
        try {
          if (!s) throw std::invalid_argument("");
          spec.exec.interp = parse_interp(s->get());
        } catch (const std::invalid_argument&) {
          errors.push_back("execution.interp" + at_line(*v) + ": must be \"auto\", \"linear\" or \"log\"");
        }
      }
    } else {
      errors.push_back("execution" + at_line(*n) + ": expected a table");
    }
  }
  if (spec.exec.out.empty()) spec.exec.out = "runs/sweep-" + spec.name;
  if (!errors.empty()) throw ConfigError(source, errors);

  // ---- base syntax once (rather than once per point)
  try {
    (void)toml::parse(spec.base_toml, spec.base_source);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw ConfigError(source,
                      {spec.base_source + ":" + std::to_string(b.line) + ":" + std::to_string(b.column) +
                       ": TOML syntax error: " + std::string(e.description())});
  }

  // ---- expansion
  if (fixed_points.empty()) fixed_points.push_back({});
  for (const auto& [key, values] : axes)
    if (values.empty())
      errors.push_back("sweep.vary." + key +
                       " gives no values (an empty list or range): the sweep would have no points");
  {  // the size first: a product of long ranges must not be expanded before it is refused
    double n = static_cast<double>(fixed_points.size());
    for (const auto& [key, values] : axes) n *= static_cast<double>(values.size());
    if (n > kMaxPoints)
      errors.push_back("the sweep expands to " + std::to_string(static_cast<long long>(std::min(n, 9e18))) +
                       " points, above the limit of " + std::to_string(static_cast<long long>(kMaxPoints)) +
                       " (split it into several sweeps)");
  }
  if (!errors.empty()) throw ConfigError(source, errors);
  const auto combos = expand_product(axes);
  std::set<std::string> all_keys;
  std::map<std::string, std::size_t> seen;
  for (const auto& fp : fixed_points)
    for (const auto& c : combos) {
      std::vector<Param> ps = fp;
      ps.insert(ps.end(), c.begin(), c.end());
      std::vector<std::string> ks;
      for (const auto& p : ps) ks.push_back(p.first);
      std::vector<Param> ordered;
      for (const auto& k : key_order(ks))
        for (const auto& p : ps)
          if (p.first == k) {
            ordered.push_back(p);
            all_keys.insert(k);
            break;
          }
      Point pt;
      pt.params = std::move(ordered);
      pt.id = point_id(pt.params);
      if (auto it = seen.find(pt.id); it != seen.end()) {
        const bool same =
            spec.points[it->second].params.size() == pt.params.size() &&
            std::equal(pt.params.begin(), pt.params.end(), spec.points[it->second].params.begin());
        errors.push_back("point " + pt.id + " (" + describe(pt.params) + ") " +
                         (same ? "is listed twice"
                               : "has the same id as point " + std::to_string(it->second + 1) + " (" +
                                     describe(spec.points[it->second].params) + ")"));
        continue;
      }
      seen.emplace(pt.id, spec.points.size());
      spec.points.push_back(std::move(pt));
    }
  spec.keys = key_order(std::vector<std::string>(all_keys.begin(), all_keys.end()));
  if (spec.points.empty() && errors.empty()) errors.push_back("the sweep has no points");
  if (!errors.empty()) throw ConfigError(source, errors);

  // ---- every point's config, validated; a message common to all points is reported once
  std::vector<std::pair<std::string, std::vector<std::size_t>>> msgs, warns;
  auto note = [](auto& list, const std::string& m, std::size_t i) {
    for (auto& [msg, ids] : list)
      if (msg == m) {
        ids.push_back(i);
        return;
      }
    list.push_back({m, {i}});
  };
  const bool name_varied = all_keys.count("run.name") > 0;
  for (std::size_t i = 0; i < spec.points.size(); ++i) {
    Point& pt = spec.points[i];
    std::vector<std::string> ov;
    for (const auto& [k, v] : pt.params) ov.push_back(k + " = " + v.toml);
    if (!name_varied) ov.push_back("run.name = " + toml_quote(pt.id));
    try {
      pt.config = parse_config_string(spec.base_toml, spec.base_source, ov);
      pt.config_toml = to_toml(pt.config);
      for (const auto& w : config_warnings(pt.config)) note(warns, w, i);
    } catch (const ConfigError& e) {
      for (const auto& m : e.errors()) note(msgs, m, i);
    }
  }
  // Errors name every point (up to cap); a warning shared by several points is printed once.
  auto render = [&](const auto& list, std::size_t cap, bool group) {
    std::vector<std::string> out;
    std::size_t dropped = 0;
    for (const auto& [msg, ids] : list) {
      if (ids.size() == spec.points.size() && ids.size() > 1) {
        out.push_back("all " + std::to_string(ids.size()) + " points: " + msg);
        continue;
      }
      if (group && ids.size() > 1) {
        out.push_back(std::to_string(ids.size()) + " points (" + spec.points[ids.front()].id +
                      ", ...): " + msg);
        continue;
      }
      for (std::size_t i : ids) {
        if (out.size() >= cap) {
          ++dropped;
          continue;
        }
        out.push_back("point " + spec.points[i].id + " (" + describe(spec.points[i].params) + "): " + msg);
      }
    }
    if (dropped) out.push_back("... and " + std::to_string(dropped) + " more");
    return out;
  };
  if (!msgs.empty()) throw ConfigError(source, render(msgs, 40, false));
  spec.warnings = render(warns, 20, true);
  return spec;
}

SweepSpec parse_sweep_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path, {"cannot open sweep file '" + path + "'"});
  std::ostringstream ss;
  ss << in.rdbuf();
  const fs::path dir = fs::path(path).parent_path();
  return parse_sweep_string(ss.str(), path, dir.empty() ? std::string(".") : dir.string());
}

}  // namespace rodpile::sweep
