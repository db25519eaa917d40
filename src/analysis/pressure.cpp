#include "analysis/pressure.hpp"

#include <algorithm>
#include <cmath>

#include "analysis/common.hpp"

namespace rodpile::analysis {

Profile pressure_profile(const State& st, const ContactList& contacts, double z0, double h_max, double g,
                         int n_bins) {
  Profile p(BinAxis{"h_over_hmax", "1", 0.0, 1.0, n_bins});
  const int c_zz = p.add_column("sigma_zz", "k_n/d");
  const int c_xx = p.add_column("sigma_xx", "k_n/d");
  const int c_yy = p.add_column("sigma_yy", "k_n/d");
  const int c_hyd = p.add_column("hydrostatic", "k_n/d");
  const int c_wa = p.add_column("weight_above", "k_n/d");
  if (!(h_max > 0)) return p;

  const double area = st.box.length(0) * st.box.length(1);
  const double dz = h_max / n_bins;
  const double vslab = area * dz;
  std::vector<double> szz(n_bins, 0.0), sxx(n_bins, 0.0), syy(n_bins, 0.0);
  const IdIndex index(st);

  // Spread f_a l_a (a = x, y, z) of one branch over the slabs its height range [za, zb] crosses.
  auto deposit = [&](double za, double zb, const Vec3& f, const Vec3& l) {
    if (za > zb) std::swap(za, zb);
    const double span = zb - za;
    const double q[3] = {f.x * l.x, f.y * l.y, f.z * l.z};
    if (!(span > 1e-12 * dz)) {                       // horizontal branch: put it where it is
      const int b = p.axis().bin((za - z0) / h_max);  // clamped: the top layer sits at h_max
      sxx[b] += q[0];
      syy[b] += q[1];
      szz[b] += q[2];
      return;
    }
    const int b0 = std::max(0, static_cast<int>(std::floor((za - z0) / dz)));
    const int b1 = std::min(n_bins - 1, static_cast<int>(std::floor((zb - z0) / dz)));
    for (int b = b0; b <= b1; ++b) {
      const double lo = z0 + b * dz, hi = lo + dz;
      const double w = (std::min(hi, zb) - std::max(lo, za)) / span;
      if (w <= 0) continue;
      sxx[b] += w * q[0];
      syy[b] += w * q[1];
      szz[b] += w * q[2];
    }
  };

  for (const ContactRecord& c : contacts) {
    const std::ptrdiff_t i = index(c.id_i);
    if (i < 0) continue;
    const Vec3 f = c.fn + c.ft;
    const Vec3 xi = st.pos[i];
    if (is_floor_contact(c)) {
      deposit(c.point.z, xi.z, f, Vec3{0, 0, xi.z - c.point.z});
      continue;
    }
    if (is_wall_contact(c)) {  // another wall: the branch vector from its contact point to the centre
      deposit(c.point.z, xi.z, f, xi - c.point);
      continue;
    }
    const std::ptrdiff_t j = index(c.id_j);
    if (j < 0) continue;
    const Vec3 l = st.box.minimum_image(xi - st.pos[j]);
    deposit(xi.z - l.z, xi.z, f, l);
  }

  const double rho_m = static_cast<double>(st.size()) * st.shape.mass / (area * h_max);
  std::vector<double> zc;
  zc.reserve(st.size());
  for (const Vec3& x : st.pos) zc.push_back(x.z);
  std::sort(zc.begin(), zc.end());
  for (int b = 0; b < n_bins; ++b) {
    p.add(c_zz, b, szz[b] / vslab);
    p.add(c_xx, b, sxx[b] / vslab);
    p.add(c_yy, b, syy[b] / vslab);
    const double h = p.axis().centre(b) * h_max;
    p.add(c_hyd, b, rho_m * g * (h_max - h));
    const auto above = zc.end() - std::upper_bound(zc.begin(), zc.end(), z0 + h);
    p.add(c_wa, b, st.shape.mass * g * static_cast<double>(above) / area);
  }
  return p;
}

}  // namespace rodpile::analysis
