#pragma once
// Seed statistics of the settle validations (val_lammps_settle_short, val_timestep_slow): a settled
// packing fraction is measured once per seed, and two sets of seeds (two codes, two time steps) are
// compared by their means within the combined standard error.
#include <cmath>
#include <numeric>
#include <vector>

namespace rodpile::validation {

/// Mean and standard error of the mean of per-seed values.
struct Stats {
  double mean = 0, sem = 0;
};

/// Stats of `x` (at least two values: the sem uses the n - 1 sample variance).
inline Stats stats(const std::vector<double>& x) {
  Stats s;
  const double n = static_cast<double>(x.size());
  s.mean = std::accumulate(x.begin(), x.end(), 0.0) / n;
  double v = 0;
  for (double a : x) v += (a - s.mean) * (a - s.mean);
  s.sem = std::sqrt(v / (n - 1) / n);
  return s;
}

/// Standard error of the difference of the means of two independent sets.
inline double combined_sem(const Stats& a, const Stats& b) {
  return std::sqrt(a.sem * a.sem + b.sem * b.sem);
}

}  // namespace rodpile::validation
