#pragma once
// Fig. 6: distribution of |cos theta| (theta = polar angle of the rod axis to vertical z) and the
// order parameter 1 - 3 <cos^2 theta> (0 isotropic, 1 all horizontal, -2 all vertical).
#include <vector>

#include "core/state.hpp"

namespace rodpile::analysis {

struct OrientationStats {
  int n_bins = 0;
  std::vector<double> counts;  ///< rods per |cos theta| bin of width 1/n_bins on [0, 1]
  double n = 0;                ///< rods counted
  double sum_cos2 = 0;         ///< sum of cos^2 theta
  double sum_cos4 = 0;         ///< sum of cos^4 theta (for the error bar)

  /// Normalised density: integral over [0, 1] is 1.
  double density(int k) const { return n > 0 ? counts[k] / (n / n_bins) : 0.0; }
  double mean_cos2() const { return n > 0 ? sum_cos2 / n : 0.0; }
  double order_parameter() const { return 1.0 - 3.0 * mean_cos2(); }
  /// Standard error of the order parameter, 3 * sqrt(var(cos^2) / n).
  double order_parameter_error() const;
  /// Pool another histogram (same n_bins).
  void merge(const OrientationStats& o);
};

/// Histogram of |u_z| for the unit axes u.
OrientationStats orientation_stats(const std::vector<Vec3>& axes, int n_bins = 20);
/// Same for all rods of a state; optionally only rods with z in [z_lo, z_hi).
OrientationStats orientation_stats(const State& st, int n_bins = 20, double z_lo = -1e300,
                                   double z_hi = 1e300);

/// Nematic order parameter S: the largest eigenvalue of Q = <(3 u u - I) / 2> over the axes
/// (1 all parallel, 0 isotropic; a finite isotropic sample gives S of order 1/sqrt(N)) [-].
double nematic_order(const std::vector<Vec3>& axes);

/// Pearson's chi^2 of the |cos theta| histogram against the uniform density of an isotropic
/// set (n_bins - 1 degrees of freedom).
double isotropy_chi2(const OrientationStats& s);

}  // namespace rodpile::analysis
