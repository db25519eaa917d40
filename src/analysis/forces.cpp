#include "analysis/forces.hpp"

#include <algorithm>

#include "analysis/common.hpp"

namespace rodpile::analysis {

Profile force_profile(const ContactList& contacts, double z0, double h_max, double mu, int n_bins) {
  Profile p(BinAxis{"h_over_hmax", "1", 0.0, 1.0, n_bins});
  const int c_n = p.add_column("contacts", "1/frame");
  const int c_h = p.add_column("h_mean", "d");
  const int c_fn = p.add_column("fn_mean", "k_n d");
  const int c_ft = p.add_column("ft_mean", "k_n d");
  const int c_ftmu = p.add_column("ft_over_mu", "k_n d");
  const int c_ratio = p.add_column("ft_over_fn", "1");
  const int c_mob = p.add_column("mobilised", "1");
  const int c_sl = p.add_column("sliding_fraction", "1");
  const int c_ov = p.add_column("overlap_mean", "d");
  const int c_ovmax = p.add_column("overlap_max", "d", Reduce::Max);
  const int c_fnmax = p.add_column("fn_max", "k_n d", Reduce::Max);
  std::vector<double> n(n_bins, 0.0);
  for (const ContactRecord& c : contacts) {
    if (c.id_j < 0) continue;
    const double h = c.point.z - z0;
    const int b = p.axis().bin(h_max > 0 ? h / h_max : 0.0);
    const double fn = norm(c.fn), ft = norm(c.ft);
    n[b] += 1;
    p.add(c_h, b, h);
    p.add(c_fn, b, fn);
    p.add(c_ft, b, ft);
    if (mu > 0) {
      p.add(c_ftmu, b, ft / mu);
      if (fn > 0) p.add(c_mob, b, ft / (mu * fn));
    }
    if (fn > 0) p.add(c_ratio, b, ft / fn);
    p.add(c_sl, b, c.sliding ? 1.0 : 0.0);
    p.add(c_ov, b, c.overlap);
    p.add(c_ovmax, b, c.overlap);
    p.add(c_fnmax, b, fn);
  }
  for (int b = 0; b < n_bins; ++b) p.add(c_n, b, n[b]);
  return p;
}

Profile sliding_profile_z(const ContactList& contacts, double z0, const BinAxis& axis,
                          double slip_threshold) {
  Profile p(axis);
  const int c_n = p.add_column("contacts", "1/frame");
  const int c_sl = p.add_column("sliding_fraction", "1");
  const int c_sc = p.add_column("spring_cap_fraction", "1");
  const int c_sp = p.add_column("slipping_fraction", "1");
  std::vector<double> n(axis.n, 0.0);
  for (const ContactRecord& c : contacts) {
    if (c.id_j < 0) continue;
    const int b = p.axis().bin(c.point.z - z0);
    n[b] += 1;
    p.add(c_sl, b, c.sliding ? 1.0 : 0.0);
    p.add(c_sc, b, c.spring_cap ? 1.0 : 0.0);
    p.add(c_sp, b, c.slip > slip_threshold ? 1.0 : 0.0);
  }
  for (int b = 0; b < axis.n; ++b) p.add(c_n, b, n[b]);
  return p;
}

namespace {

/// <|f_n|> of the rod-rod contacts (0 when there are none).
double mean_fn(const ContactList& contacts) {
  double sum = 0;
  std::size_t k = 0;
  for (const ContactRecord& c : contacts)
    if (c.id_j >= 0) {
      sum += norm(c.fn);
      ++k;
    }
  return k ? sum / static_cast<double>(k) : 0.0;
}

/// Quantile q of sorted values (nearest rank below).
double quantile(const std::vector<double>& sorted, double q) {
  if (sorted.empty()) return 0.0;
  return sorted[static_cast<std::size_t>(q * static_cast<double>(sorted.size() - 1))];
}

}  // namespace

SlipSummary slip_summary(const ContactList& contacts, double mu, double kt, double threshold) {
  SlipSummary s;
  const double strong_fn = 0.1 * mean_fn(contacts);
  std::vector<double> slips;
  double mob = 0;
  std::size_t nmob = 0;
  for (const ContactRecord& c : contacts) {
    if (c.id_j < 0) continue;
    ++s.contacts;
    const double fn = norm(c.fn);
    const bool slipping = c.slip > threshold;
    s.sliding += c.sliding;
    s.opening += c.sliding && c.opening;
    s.spring_cap += c.sliding && !c.opening && c.spring_cap;
    s.damping_cap += c.sliding && !c.opening && !c.spring_cap;
    s.slipping += slipping;
    if (fn > strong_fn) {
      ++s.strong;
      s.strong_sliding += c.sliding;
      s.strong_slipping += slipping;
    }
    slips.push_back(c.slip);
    if (fn > 0 && mu > 0) {
      mob += kt * norm(c.xi) / (mu * fn);
      ++nmob;
    }
  }
  std::sort(slips.begin(), slips.end());
  double sum = 0;
  for (double x : slips) sum += x;
  if (!slips.empty()) {
    s.slip_mean = sum / static_cast<double>(slips.size());
    s.slip_q50 = quantile(slips, 0.5);
    s.slip_q90 = quantile(slips, 0.9);
    s.slip_q99 = quantile(slips, 0.99);
    s.slip_max = slips.back();
  }
  s.mobilisation_mean = nmob ? mob / static_cast<double>(nmob) : 0.0;
  return s;
}

Profile mobilisation_histogram(const ContactList& contacts, double mu, double kt, int n_bins) {
  Profile p(BinAxis{"mobilisation", "1", 0.0, 1.25, n_bins});
  const int c_all = p.add_column("contacts", "1/frame");
  const int c_strong = p.add_column("contacts_strong", "1/frame");
  const double strong_fn = 0.1 * mean_fn(contacts);
  std::vector<double> n_all(static_cast<std::size_t>(n_bins), 0.0), n_strong = n_all;
  for (const ContactRecord& c : contacts) {
    if (c.id_j < 0) continue;
    const double fn = norm(c.fn);
    if (!(fn > 0) || !(mu > 0)) continue;
    const auto b = static_cast<std::size_t>(p.axis().bin(kt * norm(c.xi) / (mu * fn)));
    n_all[b] += 1;
    if (fn > strong_fn) n_strong[b] += 1;
  }
  for (int b = 0; b < n_bins; ++b) {  // one sample per frame and bin: merged frames average counts
    p.add(c_all, b, n_all[static_cast<std::size_t>(b)]);
    p.add(c_strong, b, n_strong[static_cast<std::size_t>(b)]);
  }
  return p;
}

FloorSummary floor_summary(const ContactList& contacts) {
  FloorSummary s;
  double sl = 0;
  for (const ContactRecord& c : contacts) {
    if (!is_floor_contact(c)) continue;
    ++s.contacts;
    s.fn_mean += norm(c.fn);
    s.ft_mean += norm(c.ft);
    sl += c.sliding;
    s.overlap_mean += c.overlap;
    s.overlap_max = std::max(s.overlap_max, c.overlap);
    s.fn_total_z += c.fn.z + c.ft.z;
  }
  if (s.contacts) {
    const double k = static_cast<double>(s.contacts);
    s.fn_mean /= k;
    s.ft_mean /= k;
    s.sliding_fraction = sl / k;
    s.overlap_mean /= k;
  }
  return s;
}

RodRodSummary rod_rod_summary(const ContactList& contacts) {
  RodRodSummary s;
  for (const ContactRecord& c : contacts) {
    if (c.id_j < 0) continue;
    ++s.contacts;
    s.sliding += c.sliding;
    s.fn_mean += norm(c.fn);
    s.ft_mean += norm(c.ft);
    s.overlap_mean += c.overlap;
    s.overlap_max = std::max(s.overlap_max, c.overlap);
  }
  if (s.contacts) {
    const double k = static_cast<double>(s.contacts);
    s.sliding_fraction = static_cast<double>(s.sliding) / k;
    s.fn_mean /= k;
    s.ft_mean /= k;
    s.overlap_mean /= k;
  }
  return s;
}

}  // namespace rodpile::analysis
