// Sweep aggregation: grouping, statistics, the mu_c interpolation and the output tables.
#include "sweep/aggregate.hpp"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <numeric>
#include <sstream>

#include "io/atomic_file.hpp"
#include "run/run_dir.hpp"

namespace fs = std::filesystem;
using nlohmann::json;

namespace rodpile::sweep {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

std::string g6(double v) {
  if (!std::isfinite(v)) return "nan";
  char b[64];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

std::string exact(double v) {
  if (!std::isfinite(v)) return "nan";
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

/// Group key robust to the last-bit noise of derived values (phi0 = N v_p / V).
double key9(double v) {
  if (v == 0 || !std::isfinite(v)) return v;
  char b[64];
  std::snprintf(b, sizeof b, "%.9e", v);
  return std::strtod(b, nullptr);
}

using rundir::find_stage;  // the one lookup rule: the last finished stage of that name

double num_at(const json& j, const char* a, const char* b, double dflt) {
  if (j.contains(a) && j[a].is_object() && j[a].contains(b) && j[a][b].is_number())
    return j[a][b].get<double>();
  return dflt;
}

double cv(const std::vector<double>& d) {
  const Stats s = stats(d);
  if (s.n < 2 || s.mean == 0) return 0;
  return s.std / std::abs(s.mean);
}

}  // namespace

RunRecord record_from_summary(const json& summary, const std::string& id) {
  RunRecord r;
  r.id = id;
  r.status = summary.value("status", "");
  const json cfg = summary.value("config", json::object());
  r.l = num_at(cfg, "system", "length", NAN);
  r.mu = num_at(cfg, "contact", "mu", NAN);
  r.phi0 = num_at(cfg, "system", "phi0", NAN);
  r.n = static_cast<std::int64_t>(num_at(cfg, "system", "rods", 0));
  r.seed = static_cast<std::uint64_t>(num_at(cfg, "run", "seed", 0));
  if (const json* s = find_stage(summary, "settle")) {
    r.has_settle = true;
    r.phi0_actual = s->value("phi0", r.phi0);
    r.phi_settled = s->value("phi_settled", kNaN);
    r.compaction = s->value("compaction", kNaN);
  }
  if (const json* c = find_stage(summary, "collapse")) {
    r.has_collapse = true;
    r.f = c->value("f", kNaN);
    r.n_out = c->value("n_out", std::int64_t{0});
  }
  return r;
}

Stats stats(const std::vector<double>& v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) {
    s.mean = s.std = s.sem = s.min = s.max = NAN;
    return s;
  }
  s.mean = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
  s.min = *std::min_element(v.begin(), v.end());
  s.max = *std::max_element(v.begin(), v.end());
  if (v.size() < 2) {
    s.std = s.sem = NAN;
    return s;
  }
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(ss / static_cast<double>(v.size() - 1));
  s.sem = s.std / std::sqrt(static_cast<double>(v.size()));
  return s;
}

std::vector<FMuRow> f_vs_mu(const std::vector<RunRecord>& runs) {
  std::map<std::pair<double, double>, std::vector<const RunRecord*>> groups;
  for (const auto& r : runs)
    if (r.has_collapse && std::isfinite(r.f)) groups[{key9(r.l), key9(r.mu)}].push_back(&r);
  std::vector<FMuRow> out;
  for (const auto& [k, rs] : groups) {
    FMuRow row;
    row.l = rs.front()->l;
    row.mu = rs.front()->mu;
    std::vector<double> f;
    double nout = 0;
    for (const auto* r : rs) {
      f.push_back(r->f);
      nout += static_cast<double>(r->n_out);
    }
    row.f = stats(f);
    row.n_out_mean = nout / static_cast<double>(rs.size());
    out.push_back(row);
  }
  return out;
}

bool grid_is_geometric(const std::vector<double>& mu) {
  if (mu.size() < 2) return false;
  for (double m : mu)
    if (!(m > 0)) return false;
  if (mu.size() == 2) return std::max(mu[0], mu[1]) >= 3.0 * std::min(mu[0], mu[1]);
  std::vector<double> d, r;
  for (std::size_t i = 0; i + 1 < mu.size(); ++i) {
    d.push_back(mu[i + 1] - mu[i]);
    r.push_back(std::log(mu[i + 1]) - std::log(mu[i]));
  }
  return cv(r) < cv(d);
}

double crossing(const std::vector<double>& mu, const std::vector<double>& f, double threshold, bool log_x,
                int dir) {
  for (std::size_t i = 0; i + 1 < mu.size(); ++i) {
    const bool a = f[i] >= threshold, b = f[i + 1] >= threshold;
    if (a == b || (dir < 0 && !a) || (dir > 0 && a)) continue;
    const double x0 = log_x ? std::log(mu[i]) : mu[i], x1 = log_x ? std::log(mu[i + 1]) : mu[i + 1];
    const double df = f[i + 1] - f[i];
    const double x = x0 + (threshold - f[i]) * (x1 - x0) / df;
    return log_x ? std::exp(x) : x;
  }
  return NAN;
}

MuC find_mu_c(double l, const std::vector<FMuRow>& rows, double threshold, Interp interp) {
  MuC m;
  m.l = l;
  m.threshold = threshold;
  std::vector<double> mu, f, sem;
  std::vector<std::size_t> n;
  for (const auto& r : rows) {
    mu.push_back(r.mu);
    f.push_back(r.f.mean);
    sem.push_back(std::isfinite(r.f.sem) ? r.f.sem : 0.0);
    n.push_back(r.f.n);
  }
  m.n_mu = mu.size();
  if (mu.empty()) {
    m.flag = "no_data";
    return m;
  }
  m.mu_min = mu.front();
  m.mu_max = mu.back();
  bool all_pos = true;
  for (double x : mu) all_pos = all_pos && x > 0;
  const bool log_x = all_pos && (interp == Interp::Log || (interp == Interp::Auto && grid_is_geometric(mu)));
  m.interp = log_x ? "log" : "linear";
  for (std::size_t i = 0; i + 1 < f.size(); ++i)
    if ((f[i] >= threshold) != (f[i + 1] >= threshold)) ++m.crossings;
  const bool all_above = std::all_of(f.begin(), f.end(), [&](double x) { return x >= threshold; });
  const bool all_below = std::all_of(f.begin(), f.end(), [&](double x) { return x < threshold; });
  if (mu.size() == 1) {
    m.flag = "single_mu";
    return m;
  }
  if (all_above) {
    m.flag = "always_collapses";  // mu_c > mu_max
    return m;
  }
  if (all_below) {
    m.flag = "always_stands";  // mu_c < mu_min
    return m;
  }
  int dir = -1;
  m.mu_c = crossing(mu, f, threshold, log_x, -1);
  if (!std::isfinite(m.mu_c)) {
    dir = +1;
    m.mu_c = crossing(mu, f, threshold, log_x, +1);
  }
  std::size_t i = 0;
  while (i + 1 < mu.size() &&
         !(mu[i] <= m.mu_c && m.mu_c <= mu[i + 1] && (f[i] >= threshold) != (f[i + 1] >= threshold)))
    ++i;
  m.mu_left = mu[i];
  m.mu_right = mu[std::min(i + 1, mu.size() - 1)];
  if (n[i] >= 2 && i + 1 < n.size() && n[i + 1] >= 2) {
    m.err_method = "sem";
    std::vector<double> hi(f), lo(f);
    for (std::size_t k = 0; k < f.size(); ++k) {
      hi[k] += sem[k];
      lo[k] -= sem[k];
    }
    // Falling f: the upper curve f + sem crosses later (mu_hi), the lower one earlier (mu_lo).
    const std::vector<double>& late = dir < 0 ? hi : lo;
    const std::vector<double>& early = dir < 0 ? lo : hi;
    double a = crossing(mu, early, threshold, log_x, dir);
    double b = crossing(mu, late, threshold, log_x, dir);
    if (!std::isfinite(a)) a = m.mu_min;
    if (!std::isfinite(b)) b = m.mu_max;
    m.mu_lo = std::min({a, b, m.mu_c});
    m.mu_hi = std::max({a, b, m.mu_c});
  } else {
    m.err_method = "bracket";
    m.mu_lo = m.mu_left;
    m.mu_hi = m.mu_right;
  }
  m.err = 0.5 * (m.mu_hi - m.mu_lo);
  m.flag = m.crossings > 1 ? "multiple_crossings" : (dir > 0 ? "rising" : "ok");
  return m;
}

std::vector<MuC> mu_c_table(const std::vector<FMuRow>& rows, double threshold, Interp interp) {
  std::map<double, std::vector<FMuRow>> by_l;
  for (const auto& r : rows) by_l[key9(r.l)].push_back(r);
  std::vector<MuC> out;
  for (auto& [k, rs] : by_l) {
    std::sort(rs.begin(), rs.end(), [](const FMuRow& a, const FMuRow& b) { return a.mu < b.mu; });
    out.push_back(find_mu_c(rs.front().l, rs, threshold, interp));
  }
  return out;
}

std::vector<CompactionRow> compaction_table(const std::vector<RunRecord>& runs) {
  std::map<std::tuple<double, double, double>, std::vector<const RunRecord*>> groups;
  for (const auto& r : runs)
    if (r.has_settle && std::isfinite(r.phi_settled))
      groups[{key9(r.l), key9(r.mu), key9(r.phi0)}].push_back(&r);
  std::vector<CompactionRow> out;
  for (const auto& [k, rs] : groups) {
    CompactionRow row;
    row.l = rs.front()->l;
    row.mu = rs.front()->mu;
    row.phi0 = rs.front()->phi0;
    std::vector<double> ps, cs;
    for (const auto* r : rs) {
      ps.push_back(r->phi_settled);
      cs.push_back(r->compaction);
    }
    row.phi_settled = stats(ps);
    row.compaction = stats(cs);
    out.push_back(row);
  }
  return out;
}

std::string f_vs_mu_csv(const std::vector<FMuRow>& rows) {
  std::string s = "l,mu,f_mean,f_sem,f_std,f_min,f_max,n_runs,n_out_mean\n";
  for (const auto& r : rows)
    s += exact(r.l) + "," + exact(r.mu) + "," + g6(r.f.mean) + "," + g6(r.f.sem) + "," + g6(r.f.std) + "," +
         g6(r.f.min) + "," + g6(r.f.max) + "," + std::to_string(r.f.n) + "," + g6(r.n_out_mean) + "\n";
  return s;
}

std::string mu_c_csv(const std::vector<MuC>& rows) {
  std::string s =
      "l,mu_c,mu_c_lo,mu_c_hi,mu_c_err,mu_left,mu_right,flag,interp,err_method,crossings,n_mu,mu_min,mu_max,"
      "threshold\n";
  for (const auto& m : rows)
    s += exact(m.l) + "," + g6(m.mu_c) + "," + g6(m.mu_lo) + "," + g6(m.mu_hi) + "," + g6(m.err) + "," +
         g6(m.mu_left) + "," + g6(m.mu_right) + "," + m.flag + "," + m.interp + "," + m.err_method + "," +
         std::to_string(m.crossings) + "," + std::to_string(m.n_mu) + "," + g6(m.mu_min) + "," +
         g6(m.mu_max) + "," + g6(m.threshold) + "\n";
  return s;
}

std::string compaction_csv(const std::vector<CompactionRow>& rows) {
  std::string s = "l,mu,phi0,phi_settled,phi_settled_sem,compaction,compaction_sem,n_runs\n";
  for (const auto& r : rows)
    s += exact(r.l) + "," + exact(r.mu) + "," + g6(r.phi0) + "," + g6(r.phi_settled.mean) + "," +
         g6(r.phi_settled.sem) + "," + g6(r.compaction.mean) + "," + g6(r.compaction.sem) + "," +
         std::to_string(r.phi_settled.n) + "\n";
  return s;
}

std::string compaction_markdown(const std::vector<CompactionRow>& rows) {
  std::string s =
      "| length l | mu | phi0 (initial) | phi_f (settled) | compaction | runs |\n"
      "|---|---|---|---|---|---|\n";
  char b[256];
  for (const auto& r : rows) {
    std::string pm;
    if (std::isfinite(r.phi_settled.sem)) {
      std::snprintf(b, sizeof b, " ± %.3f", r.phi_settled.sem);
      pm = b;
    }
    std::string cm;
    if (std::isfinite(r.compaction.sem)) {
      std::snprintf(b, sizeof b, " ± %.1f%%", 100 * r.compaction.sem);
      cm = b;
    }
    std::snprintf(b, sizeof b, "| %s | %s | %.4g | %.3f%s | %.1f%%%s | %zu |\n", exact(r.l).c_str(),
                  exact(r.mu).c_str(), r.phi0, r.phi_settled.mean, pm.c_str(), 100 * r.compaction.mean,
                  cm.c_str(), r.phi_settled.n);
    s += b;
  }
  return s;
}

std::string runs_csv(const std::vector<RunRecord>& runs) {
  std::string s = "id,status,l,mu,phi0,seed,N,phi_settled,compaction,f,n_out\n";
  for (const auto& r : runs)
    s += r.id + "," + (r.status.empty() ? "running" : r.status) + "," + exact(r.l) + "," + exact(r.mu) + "," +
         g6(r.phi0) + "," + std::to_string(r.seed) + "," + std::to_string(r.n) + "," +
         (r.has_settle ? g6(r.phi_settled) : "") + "," + (r.has_settle ? g6(r.compaction) : "") + "," +
         (r.has_collapse ? g6(r.f) : "") + "," + (r.has_collapse ? std::to_string(r.n_out) : "") + "\n";
  return s;
}

AggregateResult aggregate_dir(const std::string& dir, double threshold, Interp interp) {
  AggregateResult res;
  std::vector<std::pair<std::string, std::string>> points;  // id, run dir
  const fs::path manifest = fs::path(dir) / "sweep.json";
  if (fs::exists(manifest)) {
    std::ifstream in(manifest);
    const json m = json::parse(in);
    for (const auto& p : m.at("points")) {
      const std::string id = p.at("id").get<std::string>();
      points.emplace_back(id, (fs::path(dir) / p.value("dir", "runs/" + id)).string());
    }
  } else if (fs::is_directory(fs::path(dir) / "runs")) {
    for (const auto& e : fs::directory_iterator(fs::path(dir) / "runs"))
      if (e.is_directory()) points.emplace_back(e.path().filename().string(), e.path().string());
    std::sort(points.begin(), points.end());
  } else {
    throw std::invalid_argument("aggregate: " + dir + " holds neither sweep.json nor runs/");
  }
  for (const auto& [id, d] : points) {
    const fs::path sp = fs::path(d) / rundir::kSummary;
    if (!fs::exists(sp)) {
      ++res.missing;
      continue;
    }
    std::ifstream in(sp);
    try {
      res.runs.push_back(record_from_summary(json::parse(in), id));
    } catch (const json::exception&) {
      ++res.missing;
    }
  }
  res.f_mu = f_vs_mu(res.runs);
  res.mu_c = mu_c_table(res.f_mu, threshold, interp);
  res.compaction = compaction_table(res.runs);

  const fs::path out = fs::path(dir) / "aggregate";
  fs::create_directories(out);
  io::write_file_atomic((out / "runs.csv").string(), std::string_view(runs_csv(res.runs)));
  io::write_file_atomic((out / "f_vs_mu.csv").string(), std::string_view(f_vs_mu_csv(res.f_mu)));
  io::write_file_atomic((out / "mu_c.csv").string(), std::string_view(mu_c_csv(res.mu_c)));
  io::write_file_atomic((out / "compaction.csv").string(), std::string_view(compaction_csv(res.compaction)));
  io::write_file_atomic((out / "compaction.md").string(),
                        std::string_view(compaction_markdown(res.compaction)));

  std::ostringstream t;
  std::size_t done = 0;
  for (const auto& r : res.runs) done += r.status == "done";
  t << "aggregate of " << dir << ": " << points.size() << " points, " << done << " done, "
    << res.runs.size() - done << " unfinished or failed, " << res.missing << " without summary.json\n";
  t << "\nf = N_out/N vs mu (Fig. 4)        -> " << (out / "f_vs_mu.csv").string() << "\n";
  char b[256];
  std::snprintf(b, sizeof b, "  %8s %8s %10s %10s %5s\n", "l", "mu", "f_mean", "f_sem", "n");
  t << b;
  for (const auto& r : res.f_mu) {
    std::snprintf(b, sizeof b, "  %8s %8s %10.4f %10s %5zu\n", exact(r.l).c_str(), exact(r.mu).c_str(),
                  r.f.mean, g6(r.f.sem).c_str(), r.f.n);
    t << b;
  }
  t << "\nmu_c(l) at f = " << g6(threshold) << " (Fig. 5)       -> " << (out / "mu_c.csv").string() << "\n";
  for (const auto& m : res.mu_c) {
    if (std::isfinite(m.mu_c))
      std::snprintf(b, sizeof b, "  l = %-6s mu_c = %.4g  [%.4g, %.4g]  (%s interpolation, %s error)  %s\n",
                    exact(m.l).c_str(), m.mu_c, m.mu_lo, m.mu_hi, m.interp.c_str(), m.err_method.c_str(),
                    m.flag.c_str());
    else
      std::snprintf(b, sizeof b, "  l = %-6s no crossing: %s (mu in [%s, %s])\n", exact(m.l).c_str(),
                    m.flag.c_str(), g6(m.mu_min).c_str(), g6(m.mu_max).c_str());
    t << b;
  }
  t << "\ncompaction (Table 1)              -> " << (out / "compaction.md").string() << "\n"
    << compaction_markdown(res.compaction);
  res.text = t.str();
  return res;
}

}  // namespace rodpile::sweep
