#include "analysis/orientation.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace rodpile::analysis {

double OrientationStats::order_parameter_error() const {
  if (n < 2) return 0.0;
  const double m2 = sum_cos2 / n, m4 = sum_cos4 / n;
  return 3.0 * std::sqrt(std::max(0.0, m4 - m2 * m2) / n);
}

void OrientationStats::merge(const OrientationStats& o) {
  if (o.n_bins != n_bins) throw std::invalid_argument("OrientationStats::merge: different bins");
  for (int k = 0; k < n_bins; ++k) counts[k] += o.counts[k];
  n += o.n;
  sum_cos2 += o.sum_cos2;
  sum_cos4 += o.sum_cos4;
}

namespace {
void add_axis(OrientationStats& s, const Vec3& u) {
  const double c = std::min(1.0, std::abs(u.z) / norm(u));
  const int k = std::min(s.n_bins - 1, static_cast<int>(c * s.n_bins));
  s.counts[k] += 1;
  s.n += 1;
  s.sum_cos2 += c * c;
  s.sum_cos4 += c * c * c * c;
}
OrientationStats empty(int n_bins) {
  OrientationStats s;
  s.n_bins = n_bins;
  s.counts.assign(n_bins, 0.0);
  return s;
}
}  // namespace

OrientationStats orientation_stats(const std::vector<Vec3>& axes, int n_bins) {
  OrientationStats s = empty(n_bins);
  for (const Vec3& u : axes) add_axis(s, u);
  return s;
}

double nematic_order(const std::vector<Vec3>& axes) {
  if (axes.empty()) return 0.0;
  double q[3][3] = {};
  for (const Vec3& u0 : axes) {
    const Vec3 u = u0 / norm(u0);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) q[a][b] += u[a] * u[b];
  }
  const double inv = 1.0 / static_cast<double>(axes.size());
  for (auto& row : q)
    for (double& x : row) x *= 1.5 * inv;
  for (int a = 0; a < 3; ++a) q[a][a] -= 0.5;
  // Largest eigenvalue of the symmetric 3x3 Q by cyclic Jacobi rotations (robust for the
  // degenerate spectra of isotropic and uniaxial sets, where closed forms lose digits).
  for (int sweep = 0; sweep < 50; ++sweep) {
    const double off = q[0][1] * q[0][1] + q[0][2] * q[0][2] + q[1][2] * q[1][2];
    if (off < 1e-30) break;
    for (int p = 0; p < 2; ++p)
      for (int r = p + 1; r < 3; ++r) {
        if (q[p][r] == 0.0) continue;
        const double theta = (q[r][r] - q[p][p]) / (2.0 * q[p][r]);
        const double t = (theta >= 0 ? 1.0 : -1.0) / (std::fabs(theta) + std::sqrt(theta * theta + 1.0));
        const double c = 1.0 / std::sqrt(t * t + 1.0), sn = t * c;
        for (int k = 0; k < 3; ++k) {  // columns p, r
          const double kp = q[k][p], kr = q[k][r];
          q[k][p] = c * kp - sn * kr;
          q[k][r] = sn * kp + c * kr;
        }
        for (int k = 0; k < 3; ++k) {  // rows p, r
          const double pk = q[p][k], rk = q[r][k];
          q[p][k] = c * pk - sn * rk;
          q[r][k] = sn * pk + c * rk;
        }
      }
  }
  return std::max({q[0][0], q[1][1], q[2][2]});
}

double isotropy_chi2(const OrientationStats& s) {
  if (s.n <= 0) return 0.0;
  const double expect = s.n / s.n_bins;
  double chi2 = 0;
  for (double c : s.counts) chi2 += (c - expect) * (c - expect) / expect;
  return chi2;
}

OrientationStats orientation_stats(const State& st, int n_bins, double z_lo, double z_hi) {
  OrientationStats s = empty(n_bins);
  for (std::size_t i = 0; i < st.size(); ++i)
    if (st.pos[i].z >= z_lo && st.pos[i].z < z_hi) add_axis(s, st.axis(i));
  return s;
}

}  // namespace rodpile::analysis
