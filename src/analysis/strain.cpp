#include "analysis/strain.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

#include "analysis/common.hpp"

namespace rodpile::analysis {

namespace {

Mat3 mat_mul(const Mat3& a, const Mat3& b) {
  Mat3 c{};
  for (int r = 0; r < 3; ++r)
    for (int k = 0; k < 3; ++k)
      for (int s = 0; s < 3; ++s) c[3 * r + s] += a[3 * r + k] * b[3 * k + s];
  return c;
}

double det(const Mat3& m) {
  return m[0] * (m[4] * m[8] - m[5] * m[7]) - m[1] * (m[3] * m[8] - m[5] * m[6]) +
         m[2] * (m[3] * m[7] - m[4] * m[6]);
}

Mat3 inverse(const Mat3& m, double dt) {
  Mat3 a;  // adjugate / det
  a[0] = (m[4] * m[8] - m[5] * m[7]) / dt;
  a[1] = (m[2] * m[7] - m[1] * m[8]) / dt;
  a[2] = (m[1] * m[5] - m[2] * m[4]) / dt;
  a[3] = (m[5] * m[6] - m[3] * m[8]) / dt;
  a[4] = (m[0] * m[8] - m[2] * m[6]) / dt;
  a[5] = (m[2] * m[3] - m[0] * m[5]) / dt;
  a[6] = (m[3] * m[7] - m[4] * m[6]) / dt;
  a[7] = (m[1] * m[6] - m[0] * m[7]) / dt;
  a[8] = (m[0] * m[4] - m[1] * m[3]) / dt;
  return a;
}

constexpr Mat3 kIdentity{1, 0, 0, 0, 1, 0, 0, 0, 1};

}  // namespace

Mat3 green_lagrange(const Mat3& F) {
  Mat3 Ft;
  for (int r = 0; r < 3; ++r)
    for (int s = 0; s < 3; ++s) Ft[3 * r + s] = F[3 * s + r];
  Mat3 E = mat_mul(Ft, F);
  for (int k = 0; k < 9; ++k) E[k] = 0.5 * (E[k] - kIdentity[k]);
  return E;
}

double von_mises_shear(const Mat3& E) {
  const double xx = E[0], yy = E[4], zz = E[8];
  const double xy = E[1], xz = E[2], yz = E[5];
  return std::sqrt(xy * xy + xz * xz + yz * yz +
                   ((xx - yy) * (xx - yy) + (yy - zz) * (yy - zz) + (xx - zz) * (xx - zz)) / 6.0);
}

double default_strain_cutoff(const State& reference, double z0) {
  const double h = column_height(reference, z0);
  const double area = reference.box.length(0) * reference.box.length(1);
  double rc = 3.0;
  if (reference.size() > 0 && h > 0 && area > 0) {
    const double rho = static_cast<double>(reference.size()) / (area * h);
    rc = std::cbrt(3.0 * 30.0 / (4.0 * std::numbers::pi * rho));
  }
  for (int k = 0; k < 3; ++k)
    if (reference.box.periodic[k]) rc = std::min(rc, 0.49 * reference.box.length(k));
  return rc;
}

StrainResult atomic_strain(const State& ref, const State& cur, const StrainParams& params, double z0) {
  const std::size_t n = ref.size();
  StrainResult res;
  res.cutoff = params.cutoff > 0 ? params.cutoff : default_strain_cutoff(ref, z0);
  const double rc = res.cutoff, rc2 = rc * rc;
  res.shear.assign(n, nan());
  res.d2min.assign(n, nan());
  res.neighbors.assign(n, 0);
  res.valid.assign(n, 0);
  res.F.assign(n, kIdentity);
  if (n == 0) return res;

  bool per[3];
  for (int k = 0; k < 3; ++k) {
    per[k] = ref.box.periodic[k] && cur.box.periodic[k];
    if (per[k] && rc >= 0.5 * ref.box.length(k))
      throw std::invalid_argument("atomic_strain: cutoff must be below half the periodic box length");
  }

  // Reference coordinates (wrapped into the box on periodic axes) and displacements.
  std::vector<Vec3> q(n), u(n);
  std::vector<std::uint8_t> has(n, 0);
  const IdIndex cur_index(cur);
  for (std::size_t i = 0; i < n; ++i) {
    Vec3 x = ref.pos[i];
    for (int k = 0; k < 3; ++k)
      if (per[k]) {
        const double L = ref.box.length(k);
        x[k] -= L * std::floor((x[k] - ref.box.lo[k]) / L);
      }
    q[i] = x;
    const std::ptrdiff_t j = cur_index(ref.id[i]);
    if (j < 0) continue;
    has[i] = 1;
    const Vec3 xr = ref.unwrapped(i), xc = cur.unwrapped(static_cast<std::size_t>(j));
    for (int k = 0; k < 3; ++k) u[i][k] = per[k] ? xc[k] - xr[k] : cur.pos[j][k] - ref.pos[i][k];
  }

  // Sparse cell list: cell coordinates -> one 64-bit key, rods sorted by key.
  double origin[3], cell[3];
  std::int64_t nc[3];
  for (int k = 0; k < 3; ++k) {
    if (per[k]) {
      origin[k] = ref.box.lo[k];
      nc[k] = std::max<std::int64_t>(1, static_cast<std::int64_t>(ref.box.length(k) / rc));
      cell[k] = ref.box.length(k) / static_cast<double>(nc[k]);
    } else {
      double lo = std::numeric_limits<double>::infinity(), hi = -lo;
      for (const Vec3& x : q) {
        lo = std::min(lo, x[k]);
        hi = std::max(hi, x[k]);
      }
      origin[k] = lo;
      cell[k] = std::max(rc, (hi - lo) / double(1 << 20));
      nc[k] = static_cast<std::int64_t>((hi - lo) / cell[k]) + 1;
    }
  }
  auto cell_of = [&](const Vec3& x, int k) {
    const auto c = static_cast<std::int64_t>(std::floor((x[k] - origin[k]) / cell[k]));
    return std::clamp<std::int64_t>(c, 0, nc[k] - 1);
  };
  auto key_of = [&](std::int64_t a, std::int64_t b, std::int64_t c) {
    return static_cast<std::uint64_t>((a * nc[1] + b) * nc[2] + c);
  };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> order(n);
  for (std::size_t i = 0; i < n; ++i)
    order[i] = {key_of(cell_of(q[i], 0), cell_of(q[i], 1), cell_of(q[i], 2)), static_cast<std::uint32_t>(i)};
  std::sort(order.begin(), order.end());

  std::size_t n_valid = 0;
#pragma omp parallel for schedule(dynamic, 64) reduction(+ : n_valid)
  for (std::size_t i = 0; i < n; ++i) {
    if (!has[i]) continue;
    // Neighbouring cell indices per axis, without repeats (a periodic axis with < 3 cells).
    std::int64_t cand[3][3];
    int ncand[3];
    for (int k = 0; k < 3; ++k) {
      const std::int64_t c = cell_of(q[i], k);
      ncand[k] = 0;
      for (std::int64_t dc = -1; dc <= 1; ++dc) {
        std::int64_t cc = c + dc;
        if (per[k]) {
          cc = ((cc % nc[k]) + nc[k]) % nc[k];
        } else if (cc < 0 || cc >= nc[k]) {
          continue;
        }
        bool seen = false;
        for (int m = 0; m < ncand[k]; ++m) seen = seen || cand[k][m] == cc;
        if (!seen) cand[k][ncand[k]++] = cc;
      }
    }
    Mat3 X{}, Y{};
    int nn = 0;
    auto visit = [&](std::size_t j) {
      Vec3 d0 = q[j] - q[i];
      for (int k = 0; k < 3; ++k)
        if (per[k]) d0[k] -= ref.box.length(k) * nearest_int(d0[k] / ref.box.length(k));
      if (norm2(d0) >= rc2) return;
      const Vec3 d = d0 + u[j] - u[i];
      for (int r = 0; r < 3; ++r)
        for (int s = 0; s < 3; ++s) {
          X[3 * r + s] += d[r] * d0[s];
          Y[3 * r + s] += d0[r] * d0[s];
        }
      ++nn;
    };
    for (int a = 0; a < ncand[0]; ++a)
      for (int b = 0; b < ncand[1]; ++b)
        for (int c = 0; c < ncand[2]; ++c) {
          const std::uint64_t key = key_of(cand[0][a], cand[1][b], cand[2][c]);
          auto it = std::lower_bound(order.begin(), order.end(), std::make_pair(key, std::uint32_t{0}));
          for (; it != order.end() && it->first == key; ++it)
            if (it->second != i && has[it->second]) visit(it->second);
        }
    res.neighbors[i] = nn;
    if (nn < params.min_neighbors) continue;
    const double tr = (Y[0] + Y[4] + Y[8]) / 3.0;
    const double dY = det(Y);
    if (!(dY > 1e-10 * tr * tr * tr)) continue;  // (nearly) coplanar neighbourhood
    const Mat3 F = mat_mul(X, inverse(Y, dY));
    // D2min = sum |d - F d0|^2 needs the individual bonds: second pass over the same cells.
    double d2 = 0;
    for (int a = 0; a < ncand[0]; ++a)
      for (int b = 0; b < ncand[1]; ++b)
        for (int c = 0; c < ncand[2]; ++c) {
          const std::uint64_t key = key_of(cand[0][a], cand[1][b], cand[2][c]);
          auto it = std::lower_bound(order.begin(), order.end(), std::make_pair(key, std::uint32_t{0}));
          for (; it != order.end() && it->first == key; ++it) {
            const std::size_t j = it->second;
            if (j == i || !has[j]) continue;
            Vec3 d0 = q[j] - q[i];
            for (int k = 0; k < 3; ++k)
              if (per[k]) d0[k] -= ref.box.length(k) * nearest_int(d0[k] / ref.box.length(k));
            if (norm2(d0) >= rc2) continue;
            const Vec3 d = d0 + u[j] - u[i];
            for (int r = 0; r < 3; ++r) {
              const double e = d[r] - (F[3 * r] * d0.x + F[3 * r + 1] * d0.y + F[3 * r + 2] * d0.z);
              d2 += e * e;
            }
          }
        }
    res.F[i] = F;
    res.shear[i] = von_mises_shear(green_lagrange(F));
    res.d2min[i] = d2;
    res.valid[i] = 1;
    ++n_valid;
  }
  res.n_valid = n_valid;
  return res;
}

}  // namespace rodpile::analysis
