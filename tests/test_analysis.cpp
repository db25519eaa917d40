// Tests of the analysis layer: every observable on a synthetic configuration whose answer is
// known in closed form. Each test names the formula it checks and the tolerance it allows.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <numbers>
#include <random>
#include <sstream>
#include <string>

#include "analysis/common.hpp"
#include "analysis/contacts.hpp"
#include "analysis/forces.hpp"
#include "analysis/frame_analysis.hpp"
#include "analysis/movie.hpp"
#include "analysis/orientation.hpp"
#include "analysis/outside.hpp"
#include "analysis/packing.hpp"
#include "analysis/png.hpp"
#include "analysis/pressure.hpp"
#include "analysis/profile.hpp"
#include "analysis/render.hpp"
#include "analysis/run_analysis.hpp"
#include "analysis/sideview.hpp"
#include "analysis/strain.hpp"
#include "test_paths.hpp"

using namespace rodpile;
using namespace rodpile::analysis;

namespace {

State make_state(double l, Vec3 lo, Vec3 hi, std::array<bool, 3> periodic) {
  State st;
  st.shape = RodShape::uniform(1.0, l, 1.0);
  st.box.lo = lo;
  st.box.hi = hi;
  st.box.periodic = periodic;
  return st;
}

void add(State& st, std::int64_t id, Vec3 x, Vec3 u) { st.add_rod(id, x, quat_from_axis(u / norm(u))); }

std::filesystem::path scratch_dir(const std::string& name) {
  const auto d = std::filesystem::path(rodpile::testing::binary_dir()) / "test_analysis_out" / name;
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

ContactRecord rod_rod(std::int64_t i, std::int64_t j, Vec3 point, Vec3 fn, bool end_i, double s_i, bool end_j,
                      double s_j) {
  ContactRecord c;
  c.id_i = i;
  c.id_j = j;
  c.point = point;
  c.fn = fn;
  c.normal = norm(fn) > 0 ? fn / norm(fn) : Vec3{0, 0, 1};
  c.end_i = end_i;
  c.end_j = end_j;
  c.s_i = s_i;
  c.s_j = s_j;
  return c;
}

ContactRecord floor_contact(std::int64_t i, int cap, Vec3 point, Vec3 fn) {
  ContactRecord c;
  c.id_i = i;
  c.id_j = -1;
  c.cap = cap;
  c.point = point;
  c.fn = fn;
  c.normal = {0, 0, 1};
  c.end_i = true;
  return c;
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Profiles: value = sum/count; merging adds sums and counts (pooled mean), Max keeps the maximum.
TEST(Profile, MeanMaxAndMerge) {
  Profile a(BinAxis{"h", "", 0.0, 1.0, 4});
  const int m = a.add_column("m", "");
  const int x = a.add_column("x", "", Reduce::Max);
  a.add(m, a.axis().bin(0.1), 2.0);
  a.add(m, a.axis().bin(0.1), 4.0);
  a.add(x, 0, 3.0);
  Profile b = a;
  b.add(m, 0, 9.0);
  b.add(x, 0, 7.0);
  a.merge(b);
  EXPECT_DOUBLE_EQ(a.value(m, 0), (2 + 4 + 2 + 4 + 9) / 5.0);
  EXPECT_DOUBLE_EQ(a.value(x, 0), 7.0);
  EXPECT_TRUE(std::isnan(a.value(m, 3)));
  EXPECT_EQ(a.axis().bin(-5.0), 0);  // clamped
  EXPECT_EQ(a.axis().bin(1.0), 3);
  EXPECT_EQ(a.axis().bin_or_none(1.0), -1);
  Profile c(BinAxis{"h", "", 0.0, 1.0, 5});
  EXPECT_THROW(a.merge(c), std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// N_out: COM outside [y_lo, y_hi] (boundary counts as inside), stored y (walls present: the wrapped column).
TEST(Outside, HandPlacedRods) {
  State st = make_state(10, {0, 0, 0}, {20, 10, 50}, {true, false, false});
  add(st, 0, {1, -0.5, 1}, {1, 0, 0});  // out (below y_lo)
  add(st, 1, {1, 5.0, 1}, {0, 1, 0});   // in
  add(st, 2, {1, 10.0, 1}, {0, 1, 0});  // on the boundary: in
  add(st, 3, {1, 12.0, 1}, {0, 0, 1});  // out
  add(st, 4, {1, 9.0, 1}, {1, 0, 0});   // in, even with an x image counter
  st.image[4] = {3, 0, 0};
  st.image[1] = {0, 2, 0};  // y open: the stale y image counter must be ignored
  const OutsideCount c = count_outside(st, 0.0, 10.0);
  EXPECT_EQ(c.n, 5u);
  EXPECT_EQ(c.n_out, 2u);
  EXPECT_DOUBLE_EQ(c.f, 0.4);

  // With y still periodic (walls present) the wrapped column is the one the collapse starts
  // from (open_axis keeps it): the y image counter of rod 1 does not put it outside.
  st.box.periodic[1] = true;
  st.pos[0].y = 0.5;
  st.pos[3].y = 9.5;
  EXPECT_EQ(count_outside(st, 0.0, 10.0).n_out, 0u);
  st.pos[3].y = 10.5;  // a stored position beyond y_hi still counts
  const auto series = outside_series({st, st}, 0.0, 10.0);
  ASSERT_EQ(series.size(), 2u);
  EXPECT_DOUBLE_EQ(series[1].f, 0.2);
}

// ---------------------------------------------------------------------------------------------
// phi = N v_p / (Lx Ly h_max) with h_max = top COM - z0; bulk slab counts centres in
// [0.25, 0.75) h_max. Lattice of vertical rods: exact to 1e-14.
TEST(Packing, LatticeWithHmax) {
  const double l = 4.0;
  State st = make_state(l, {0, 0, 0}, {6, 4, 100}, {true, true, false});
  const int K = 8;  // layers, spacing l + d = 5, first centre at z = 2.5
  std::int64_t id = 0;
  for (int k = 0; k < K; ++k)
    for (int ix = 0; ix < 3; ++ix)
      for (int iy = 0; iy < 2; ++iy) add(st, id++, {1.0 + 2 * ix, 1.0 + 2 * iy, 2.5 + 5.0 * k}, {0, 0, 1});
  EXPECT_NEAR(estimate_floor_z(st), 0.0, 1e-14);
  const PackingFraction p = packing_fraction(st, 0.0);
  EXPECT_NEAR(p.h_max, 2.5 + 5.0 * (K - 1), 1e-14);
  EXPECT_NEAR(p.phi, 48 * st.shape.volume() / (24.0 * p.h_max), 1e-14);
  // slab [9.375, 28.125): centres 12.5, 17.5, 22.5, 27.5 -> 4 layers of 6
  EXPECT_EQ(p.n_slab, 24u);
  EXPECT_NEAR(p.phi_bulk, 24 * st.shape.volume() / (24.0 * 0.5 * p.h_max), 1e-14);
  EXPECT_NEAR(compaction(0.1, 0.126), 0.26, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Orientation: all horizontal -> 1 - 3<cos^2> = 1 and all mass in the first |cos| bin; all
// vertical -> -2; isotropic (uniform on the sphere, so |cos| uniform on [0,1], <cos^2> = 1/3,
// var(cos^2) = 1/5 - 1/9 = 4/45) -> S = 0 within 3 sigma, sigma = 3 sqrt(4/45 / N).
TEST(Orientation, HorizontalVerticalIsotropic) {
  std::vector<Vec3> hor, ver;
  for (int k = 0; k < 100; ++k) {
    const double a = 0.1 * k;
    hor.push_back({std::cos(a), std::sin(a), 0});
    ver.push_back({0, 0, k % 2 ? 1.0 : -1.0});
  }
  const OrientationStats h = orientation_stats(hor, 10);
  EXPECT_NEAR(h.order_parameter(), 1.0, 1e-15);
  EXPECT_DOUBLE_EQ(h.counts[0], 100.0);
  EXPECT_DOUBLE_EQ(h.density(0), 10.0);  // all of the unit integral in a bin of width 0.1
  const OrientationStats v = orientation_stats(ver, 10);
  EXPECT_NEAR(v.order_parameter(), -2.0, 1e-15);
  EXPECT_DOUBLE_EQ(v.counts[9], 100.0);

  std::mt19937_64 rng(12345);
  std::normal_distribution<double> gauss;
  const int N = 100000;
  std::vector<Vec3> iso(N);
  for (auto& u : iso) {
    u = {gauss(rng), gauss(rng), gauss(rng)};
    u = u / norm(u);
  }
  const OrientationStats s = orientation_stats(iso, 20);
  const double sigma = 3.0 * std::sqrt(4.0 / 45.0 / N);
  EXPECT_LT(std::abs(s.order_parameter()), 3.0 * sigma);
  EXPECT_NEAR(s.order_parameter_error(), sigma, 0.05 * sigma);
  double integral = 0;
  for (int k = 0; k < 20; ++k) {
    integral += s.density(k) / 20.0;
    // Binomial count per bin: p = 1/20, sd of density = sqrt(p(1-p)/N)/p; allow 5 sd.
    EXPECT_NEAR(s.density(k), 1.0, 5.0 * std::sqrt(0.05 * 0.95 / N) / 0.05);
  }
  EXPECT_NEAR(integral, 1.0, 1e-12);

  // Same via a State; merge pools the counts.
  State st = make_state(10, {0, 0, 0}, {10, 10, 10}, {true, true, true});
  for (int k = 0; k < 10; ++k) add(st, k, {1, 1, 1.0 * k}, hor[k]);
  OrientationStats a = orientation_stats(st, 10), b = orientation_stats(st, 10, 0.0, 4.5);
  EXPECT_DOUBLE_EQ(b.n, 5.0);
  a.merge(b);
  EXPECT_DOUBLE_EQ(a.n, 15.0);
  EXPECT_NEAR(a.order_parameter(), 1.0, 1e-15);
}

// ---------------------------------------------------------------------------------------------
// Contacts: hand-made list with known side/end counts, both-ends fraction and sliding fraction.
TEST(Contacts, SideEndBothEndsAndSliding) {
  const double l = 10, h = 5;
  State st = make_state(l, {0, 0, 0}, {40, 40, 40}, {true, true, false});
  add(st, 10, {10, 10, 0.5}, {1, 0, 0});   // slot 0, bottom, on the floor
  add(st, 11, {10, 10, 1.5}, {0, 1, 0});   // slot 1
  add(st, 12, {10, 10, 2.5}, {1, 0, 0});   // slot 2
  add(st, 13, {10, 10, 20.5}, {1, 0, 0});  // slot 3, top: h_max = 20
  ContactList cl;
  // Rod 12 touches 11 with its -l/2 end and 13 with its +l/2 end: both ends.
  cl.push_back(rod_rod(12, 11, {5, 10, 2}, {0, 0, 0.01}, true, -h, false, 0.3));
  cl.push_back(rod_rod(13, 12, {15, 10, 3}, {0, 0, 0.02}, false, 1.0, true, +h));
  // 11 on 10: side for both, sliding.
  ContactRecord c = rod_rod(11, 10, {10, 10, 1}, {0, 0, 0.03}, false, 0, false, 0);
  c.sliding = true;
  c.ft = {0.001, 0, 0};
  c.overlap = 0.02;
  cl.push_back(c);
  // 13 touches 10 with its -l/2 end (end for 13 only), also sliding.
  c = rod_rod(13, 10, {10, 10, 19}, {0, 0, 0.01}, true, -h, false, 2);
  c.sliding = true;
  c.overlap = 0.05;
  cl.push_back(c);
  cl.push_back(floor_contact(10, 0, {5, 10, 0}, {0, 0, 0.05}));
  cl.push_back(floor_contact(10, 1, {15, 10, 0}, {0, 0, 0.05}));
  cl.push_back(rod_rod(99, 10, {0, 0, 0}, {0, 0, 1}, false, 0, false, 0));  // unknown id

  const RodContacts rc = count_rod_contacts(st, cl);
  EXPECT_EQ(rc.n_rod_rod, 4u);
  EXPECT_EQ(rc.n_floor, 2u);
  EXPECT_EQ(rc.n_unmatched, 1u);
  EXPECT_EQ(rc.side, (std::vector<int>{2, 2, 0, 1}));
  EXPECT_EQ(rc.end, (std::vector<int>{0, 0, 2, 1}));
  EXPECT_EQ(rc.floor, (std::vector<int>{2, 0, 0, 0}));
  const ContactSummary s = summarize_contacts(rc);
  EXPECT_DOUBLE_EQ(s.side_per_rod, 5.0 / 4);
  EXPECT_DOUBLE_EQ(s.end_per_rod, 3.0 / 4);
  EXPECT_DOUBLE_EQ(s.z_per_rod, 2.0 * 4 / 4);         // each rod-rod contact counts for both rods
  EXPECT_DOUBLE_EQ(s.frac_both_ends, 1.0 / 4);        // rod 12
  EXPECT_DOUBLE_EQ(s.frac_both_ends_floor, 2.0 / 4);  // + rod 10 via its two floor caps
  EXPECT_DOUBLE_EQ(s.frac_one_end, 1.0 / 4);          // rod 13
  EXPECT_DOUBLE_EQ(s.frac_rattlers, 0.0);

  // Profile over h/h_max in 4 bins (h_max = 20): rods 10, 11, 12 in bin 0, rod 13 in bin 3.
  const Profile p = contact_profile(st, rc, 0.0, 20.0, 4);
  EXPECT_DOUBLE_EQ(p.value("rods", 0), 3.0);
  EXPECT_DOUBLE_EQ(p.value("side_per_rod", 0), 4.0 / 3);
  EXPECT_DOUBLE_EQ(p.value("end_per_rod", 0), 2.0 / 3);
  EXPECT_DOUBLE_EQ(p.value("frac_both_ends", 0), 1.0 / 3);
  EXPECT_DOUBLE_EQ(p.value("side_per_rod", 3), 1.0);
  EXPECT_DOUBLE_EQ(p.value("rods", 1), 0.0);
  EXPECT_TRUE(std::isnan(p.value("side_per_rod", 1)));

  // Forces by contact point height: bin 0 has the contacts at z = 1, 2, 3; bin 3 the one at 19.
  const Profile f = force_profile(cl, 0.0, 20.0, 0.1, 4);
  EXPECT_DOUBLE_EQ(f.value("contacts", 0), 4.0);  // includes the unmatched one at z = 0
  EXPECT_DOUBLE_EQ(f.value("sliding_fraction", 0), 1.0 / 4);
  EXPECT_DOUBLE_EQ(f.value("sliding_fraction", 3), 1.0);
  EXPECT_DOUBLE_EQ(f.value("overlap_max", 0), 0.02);
  EXPECT_DOUBLE_EQ(f.value("overlap_max", 3), 0.05);
  EXPECT_DOUBLE_EQ(f.value("fn_mean", 0), (0.01 + 0.02 + 0.03 + 1.0) / 4);
  EXPECT_DOUBLE_EQ(f.value("ft_over_mu", 0), 0.001 / 0.1 / 4);
  const Profile sz = sliding_profile_z(cl, 0.0, BinAxis{"z", "d", 0, 20, 2});
  EXPECT_DOUBLE_EQ(sz.value("sliding_fraction", 0), 1.0 / 4);
  EXPECT_DOUBLE_EQ(sz.value("sliding_fraction", 1), 1.0);
  const RodRodSummary rr = rod_rod_summary(cl);
  EXPECT_EQ(rr.contacts, 5u);
  EXPECT_DOUBLE_EQ(rr.sliding_fraction, 2.0 / 5);
  const FloorSummary fs = floor_summary(cl);
  EXPECT_EQ(fs.contacts, 2u);
  EXPECT_DOUBLE_EQ(fs.fn_total_z, 0.1);
}

// ---------------------------------------------------------------------------------------------
// Hydrostatic column: horizontal rods stacked in layers of spacing 1 (side on side), each contact
// carrying the weight of the rods above it, floor caps carrying the column. The slab contact
// stress must equal the slab average of W(z)/A, W(z) = m g * #(rods with centre above z), to
// 1e-10 relative (the branch split is exact for vertical branches); and it must follow the linear
// law rho_m g (h_max - h) within 3% of rho_m g h_max (a half-layer offset of a 40-layer column).
TEST(Pressure, HydrostaticColumnIsLinear) {
  const double l = 4, g = 1e-3, m = 1;
  const int nx = 3, ny = 4, K = 40;
  State st = make_state(l, {0, 0, 0}, {nx * 5.0, ny * 1.0, 100}, {true, true, false});
  ContactList cl;
  std::int64_t id = 0;
  for (int k = 0; k < K; ++k)
    for (int ix = 0; ix < nx; ++ix)
      for (int iy = 0; iy < ny; ++iy) {
        const Vec3 x{2.5 + 5.0 * ix, 0.5 + iy, 0.5 + k};
        add(st, id, x, {1, 0, 0});
        const double load = (K - k) * m * g;  // this rod and all above it
        if (k == 0) {
          cl.push_back(floor_contact(id, 0, {x.x - 2, x.y, 0}, {0, 0, 0.5 * load}));
          cl.push_back(floor_contact(id, 1, {x.x + 2, x.y, 0}, {0, 0, 0.5 * load}));
        } else {
          cl.push_back(rod_rod(id, id - nx * ny, {x.x, x.y, x.z - 0.5}, {0, 0, load}, false, 0, false, 0));
        }
        // a horizontal side contact: must not change sigma_zz
        if (iy > 0)
          cl.push_back(rod_rod(id, id - 1, {x.x, x.y - 0.5, x.z}, {0, 0.002, 0}, false, 0, false, 0));
        ++id;
      }
  const double z0 = 0, h_max = K - 0.5, area = nx * 5.0 * ny;
  const int nb = 10;
  const Profile p = pressure_profile(st, cl, z0, h_max, g, nb);
  const double dz = h_max / nb;
  const double rho_m = K * nx * ny * m / (area * h_max);
  for (int b = 0; b < nb; ++b) {
    // exact slab average of the step function W(z)/A
    const double zlo = b * dz, zhi = zlo + dz;
    double integral = 0;
    for (int k = 0; k <= K; ++k) {  // on (c_{k-1}, c_k) the rods above are layers k..K-1
      const double a = k == 0 ? 0.0 : k - 0.5, c = k == K ? 1e9 : k + 0.5;
      const double ov = std::min(c, zhi) - std::max(a, zlo);
      if (ov > 0) integral += ov * (K - k) * nx * ny * m * g / area;
    }
    const double expect = integral / dz;
    EXPECT_NEAR(p.value("sigma_zz", b), expect, 1e-10 * expect) << "slab " << b;
    const double hc = (b + 0.5) * dz;
    EXPECT_NEAR(p.value("hydrostatic", b), rho_m * g * (h_max - hc), 1e-15);
    EXPECT_NEAR(p.value("sigma_zz", b), rho_m * g * (h_max - hc), 0.03 * rho_m * g * h_max) << "slab " << b;
    EXPECT_NEAR(p.value("sigma_xx", b), 0.0, 1e-15);
    // sigma_yy: nx (ny - 1) horizontal side contacts per layer, f_y l_y = 0.002 * 1 each, all in
    // the slab holding the layer's centre 0.5 + k (the top layer, at h_max, in the last slab).
    int layers = 0;
    for (int k = 0; k < K; ++k) layers += std::min(nb - 1, static_cast<int>((0.5 + k) / dz)) == b;
    EXPECT_NEAR(p.value("sigma_yy", b), layers * nx * (ny - 1) * 0.002 / (area * dz), 1e-15);
    // weight_above: layers k with centre 0.5 + k > hc, i.e. K - 1 - floor(hc - 0.5) of them
    const double wa = m * g * (K - 1 - std::floor(hc - 0.5)) * nx * ny / area;
    EXPECT_NEAR(p.value("weight_above", b), wa, 1e-12);
  }
  // The floor carries the whole weight.
  EXPECT_NEAR(floor_summary(cl).fn_total_z, K * nx * ny * m * g, 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Strain: an affine simple shear x -> x + gamma z has F = I + gamma e_x e_z^T exactly, hence
// E_xz = gamma/2, E_zz = gamma^2/2 and eta_vM = sqrt(gamma^2/4 + gamma^4/12); the least-squares
// fit reproduces it for every rod with a full-rank neighbourhood to 1e-10, D2min ~ 0.
TEST(Strain, SimpleShearIsExact) {
  const double gamma = 0.1;
  const double expect = std::sqrt(gamma * gamma / 4 + std::pow(gamma, 4) / 12);
  // Periodic in x and y (shear along x is compatible with x periodicity), open in z.
  State ref = make_state(10, {0, 0, 0}, {24, 24, 24}, {true, true, false});
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> U(0.0, 24.0);
  for (int i = 0; i < 3000; ++i) add(ref, 1000 + i, {U(rng), U(rng), U(rng)}, {0, 0, 1});
  add(ref, 5000, {12, 12, 500}, {0, 0, 1});  // isolated: invalid
  State cur = ref;
  for (std::size_t i = 0; i < cur.size(); ++i) {
    cur.pos[i].x += gamma * ref.pos[i].z;
    // wrap back into the box, as the engine would, counting the image
    const double L = 24;
    const double w = std::floor(cur.pos[i].x / L);
    cur.pos[i].x -= w * L;
    cur.image[i][0] += static_cast<int>(w);
  }
  StrainParams sp;
  sp.cutoff = 4.0;
  const StrainResult r = atomic_strain(ref, cur, sp, 0.0);
  ASSERT_EQ(r.shear.size(), ref.size());
  EXPECT_FALSE(r.valid.back());
  EXPECT_TRUE(std::isnan(r.shear.back()));
  std::size_t checked = 0;
  for (std::size_t i = 0; i + 1 < ref.size(); ++i) {
    if (!r.valid[i]) continue;
    EXPECT_NEAR(r.shear[i], expect, 1e-10);
    EXPECT_NEAR(r.F[i][2], gamma, 1e-10);  // F_xz
    EXPECT_LT(r.d2min[i], 1e-18);
    ++checked;
  }
  EXPECT_GT(checked, 2900u);  // interior and boundary rods alike (open z boundary still full rank)
}

// A rigid rotation is no strain (E = 0 exactly), a uniaxial stretch x -> (1+e) x gives
// E_xx = e + e^2/2 and eta = sqrt(2/6) E_xx.
TEST(Strain, RotationAndStretch) {
  EXPECT_NEAR(von_mises_shear(green_lagrange(
                  {std::cos(0.3), -std::sin(0.3), 0, std::sin(0.3), std::cos(0.3), 0, 0, 0, 1})),
              0.0, 1e-15);
  const double e = 0.05, Exx = e + e * e / 2;
  EXPECT_NEAR(von_mises_shear(green_lagrange({1 + e, 0, 0, 0, 1, 0, 0, 0, 1})), std::sqrt(2.0 / 6.0) * Exx,
              1e-15);
}

// The cell list finds exactly the neighbours of a brute-force minimum-image search, also with
// only two cells along a periodic axis (L = 9, cutoff 4).
TEST(Strain, CellListMatchesBruteForce) {
  State ref = make_state(5, {0, 0, 0}, {9, 20, 30}, {true, true, false});
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  for (int i = 0; i < 400; ++i) add(ref, i, {9 * U(rng), 20 * U(rng), 30 * U(rng)}, {1, 0, 0});
  StrainParams sp;
  sp.cutoff = 4.0;
  const StrainResult r = atomic_strain(ref, ref, sp, 0.0);
  for (std::size_t i = 0; i < ref.size(); ++i) {
    int nb = 0;
    for (std::size_t j = 0; j < ref.size(); ++j)
      if (j != i && norm2(ref.box.minimum_image(ref.pos[j] - ref.pos[i])) < 16.0) ++nb;
    ASSERT_EQ(r.neighbors[i], nb) << i;
    if (r.valid[i]) {
      EXPECT_NEAR(r.shear[i], 0.0, 1e-12);
    }
  }
  sp.cutoff = 5.0;  // >= L/2 on x
  EXPECT_THROW(atomic_strain(ref, ref, sp, 0.0), std::invalid_argument);
}

// Opening y: a bond across the former periodic y boundary is dropped, so rods on both new free
// surfaces see only their own side and an unmoved column has zero strain.
TEST(Strain, OpenedAxisDropsCrossBonds) {
  State ref = make_state(5, {0, 0, 0}, {20, 20, 20}, {true, true, false});
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(0.0, 20.0);
  for (int i = 0; i < 1500; ++i) add(ref, i, {U(rng), U(rng), U(rng)}, {1, 0, 0});
  ref.image[5] = {0, 3, 0};  // history of crossings during settling
  State cur = ref;
  cur.box.periodic[1] = false;
  StrainParams sp;
  sp.cutoff = 4.0;
  const StrainResult r = atomic_strain(ref, cur, sp, 0.0);
  std::size_t nvalid = 0;
  for (std::size_t i = 0; i < ref.size(); ++i)
    if (r.valid[i]) {
      EXPECT_NEAR(r.shear[i], 0.0, 1e-12);
      ++nvalid;
    }
  EXPECT_GT(nvalid, 1400u);
}

// ---------------------------------------------------------------------------------------------
// Run-out: foot = rods touching the floor; R = 99th percentile of |y - y_c| (linear
// interpolation), relative = (R - L0/2)/(L0/2). Hand-placed flat rods, exact.
TEST(SideView, RunOut) {
  State st = make_state(10, {0, 0, 0}, {20, 20, 50}, {true, false, false});
  // flat rods (lowest point 0) at |y - 10| = 0..100, one rod far up (not on the floor)
  for (int k = 0; k <= 100; ++k) add(st, k, {5, 10.0 + (k % 2 ? k : -k), 0.5}, {1, 0, 0});
  add(st, 200, {5, 300, 30}, {1, 0, 0});
  const RunOut r = run_out(st, 0, 20, 0.0);
  EXPECT_EQ(r.n_foot, 101u);
  EXPECT_NEAR(r.runout, 99.0, 1e-12);  // 99th percentile of 0..100
  EXPECT_NEAR(r.runout_max, 100.0, 1e-12);
  EXPECT_NEAR(r.runout_all_max, 290.0, 1e-12);
  EXPECT_NEAR(r.relative, (99.0 - 10.0) / 10.0, 1e-12);
  const auto sv = side_view(st);
  EXPECT_EQ(sv.size(), st.size());
  EXPECT_EQ(sv.back().id, 200);
  EXPECT_DOUBLE_EQ(sv.back().y, 300.0);
}

// ---------------------------------------------------------------------------------------------
// Ray-capsule: ray along -x from x = 10 at height z = 0.3 hits a horizontal capsule (axis y,
// r = 0.5) at t = 10 - sqrt(r^2 - 0.3^2) with normal (sqrt(r^2 - 0.09), 0, 0.3)/r; through a cap.
TEST(Render, RayCapsule) {
  const Vec3 a{0, -2, 0}, b{0, 2, 0};
  auto hit = ray_capsule({10, 0, 0.3}, {-1, 0, 0}, a, b, 0.5);
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->first, 10 - 0.4, 1e-12);
  EXPECT_NEAR(hit->second.x, 0.8, 1e-12);
  EXPECT_NEAR(hit->second.z, 0.6, 1e-12);
  hit = ray_capsule({10, 2.3, 0}, {-1, 0, 0}, a, b, 0.5);  // end ball at y = 2
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->first, 10 - 0.4, 1e-12);
  EXPECT_FALSE(ray_capsule({10, 2.6, 0}, {-1, 0, 0}, a, b, 0.5));
  EXPECT_FALSE(ray_capsule({10, 0, 0.51}, {-1, 0, 0}, a, b, 0.5));
  hit = ray_capsule({0, -10, 0}, {0, 1, 0}, a, b, 0.5);  // along the axis: hits the ball at y = -2
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->first, 10 - 2.5, 1e-12);
}

// One rod in the y-z side view at 10 px/d: pixels whose centres lie inside the projected capsule
// by more than 0.15 d (1.5 px) are coloured, those outside by as much are
// background; a horizontal rod is dark red (R > G, B); a rod in front hides one behind it.
TEST(Render, OneRodPixelsAndOcclusion) {
  State st = make_state(4, {-10, -10, -10}, {10, 10, 10}, {true, true, true});
  add(st, 0, {0, 0, 0}, {0, 1, 0});
  RenderOptions opt = view_side_yz(100);
  opt.height = 100;
  opt.pixels_per_d = 10;
  opt.window = std::array<double, 4>{-5, 5, -5, 5};
  const Image img = render(st, opt);
  ASSERT_EQ(img.width, 100);
  ASSERT_EQ(img.height, 100);
  int inside = 0;
  for (int py = 0; py < 100; ++py)
    for (int px = 0; px < 100; ++px) {
      const double y = (px + 0.5 - 50) / 10.0, z = -(py + 0.5 - 50) / 10.0;  // screen right = +y
      const double dy = std::max(0.0, std::abs(y) - 2.0);
      const double dist = std::hypot(dy, z);
      const std::uint8_t* c = img.at(px, py);
      const bool bg = c[0] == 255 && c[1] == 255 && c[2] == 255;
      if (dist < 0.5 - 0.15) {
        EXPECT_FALSE(bg) << px << "," << py;
        EXPECT_GT(c[0], c[1]);
        EXPECT_GT(c[0], c[2]);
        ++inside;
      } else if (dist > 0.5 + 0.15) {
        EXPECT_TRUE(bg) << px << "," << py;
      }
    }
  EXPECT_GT(inside, 250);  // area 3.18 d^2 = 318 px, less the rows cut by the 0.15 d margin

  // A vertical rod at x = 0 behind a horizontal one at x = 2 (camera on the +x side).
  State two = make_state(4, {-10, -10, -10}, {10, 10, 10}, {true, true, true});
  add(two, 0, {0, 0, 0}, {0, 0, 1});
  add(two, 1, {2, 0, 0}, {0, 1, 0});
  const Image im2 = render(two, opt);
  const std::uint8_t* centre = im2.at(50, 50);
  const std::uint8_t* top = im2.at(50, 30);  // z = 1.95: only the vertical rod
  EXPECT_GT(centre[0], 2 * centre[1] + 1);   // dark red: the horizontal rod in front
  EXPECT_GT(top[1], 150);                    // yellow: vertical rod
  EXPECT_GT(top[0], 150);
}

// PNG: signature, IHDR (width, height, depth 8, colour type 2) and chunk CRCs; then decoded by an
// independent reader (matplotlib's imread under Debian's /usr/bin/python3) if present.
TEST(Render, PngSignatureIhdrAndDecode) {
  Image img(7, 5, 10, 20, 30);
  img.at(3, 2)[0] = 200;
  img.at(6, 4)[2] = 250;
  const std::vector<std::uint8_t> b = encode_png(img);
  const std::uint8_t sig[8] = {0x89, 'P', 'N', 'G', 0x0d, 0x0a, 0x1a, 0x0a};
  ASSERT_GT(b.size(), 33u);
  for (int k = 0; k < 8; ++k) EXPECT_EQ(b[k], sig[k]);
  auto u32 = [&](std::size_t o) {
    return (std::uint32_t(b[o]) << 24) | (std::uint32_t(b[o + 1]) << 16) | (std::uint32_t(b[o + 2]) << 8) |
           b[o + 3];
  };
  EXPECT_EQ(u32(8), 13u);
  EXPECT_EQ(std::string(b.begin() + 12, b.begin() + 16), "IHDR");
  EXPECT_EQ(u32(16), 7u);
  EXPECT_EQ(u32(20), 5u);
  EXPECT_EQ(b[24], 8);
  EXPECT_EQ(b[25], 2);
  // walk all chunks and verify each CRC
  std::size_t o = 8;
  std::vector<std::string> types;
  while (o + 12 <= b.size()) {
    const std::uint32_t len = u32(o);
    types.emplace_back(b.begin() + o + 4, b.begin() + o + 8);
    const uLong crc = crc32(0L, b.data() + o + 4, len + 4);
    EXPECT_EQ(u32(o + 8 + len), static_cast<std::uint32_t>(crc)) << types.back();
    o += 12 + len;
  }
  EXPECT_EQ(o, b.size());
  EXPECT_EQ(types, (std::vector<std::string>{"IHDR", "IDAT", "IEND"}));

  const auto dir = scratch_dir("png");
  write_png(dir / "t.png", img);
  if (!std::filesystem::exists("/usr/bin/python3") ||
      std::system("/usr/bin/python3 -c 'import matplotlib.image' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "no /usr/bin/python3 with matplotlib";
  const std::string out = (dir / "decoded.txt").string();
  const std::string cmd =
      "/usr/bin/python3 -c \"import matplotlib.image as m; a = m.imread('" + (dir / "t.png").string() +
      "'); print(a.shape[0], a.shape[1], a.shape[2], round(a[2,3,0]*255), round(a[4,6,2]*255), "
      "round(a[0,0,1]*255))\" > " +
      out;
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  std::ifstream f(out);
  int h = 0, w = 0, c = 0, r1 = 0, b1 = 0, g0 = 0;
  f >> h >> w >> c >> r1 >> b1 >> g0;
  EXPECT_EQ(h, 5);
  EXPECT_EQ(w, 7);
  EXPECT_EQ(c, 3);
  EXPECT_EQ(r1, 200);
  EXPECT_EQ(b1, 250);
  EXPECT_EQ(g0, 20);
}

// Movie: frames written with a fixed size; an MP4 when ffmpeg exists.
TEST(Render, MovieFrames) {
  std::vector<State> frames;
  for (int k = 0; k < 3; ++k) {
    State st = make_state(4, {-10, -10, -10}, {10, 10, 10}, {true, true, true});
    add(st, 0, {0, 0.5 * k, 0}, {0, std::cos(0.5 * k), std::sin(0.5 * k)});
    add(st, 1, {0, -3, 1}, {0, 0, 1});
    frames.push_back(st);
  }
  const auto dir = scratch_dir("movie");
  RenderOptions opt = view_oblique(64);
  const MovieResult r = render_movie(frames, dir, opt, 10);
  ASSERT_EQ(r.frames.size(), 3u);
  for (const auto& p : r.frames) EXPECT_TRUE(std::filesystem::exists(p));
  EXPECT_EQ(r.frames[1].filename(), "frame_00001.png");
  if (have_ffmpeg()) {
    EXPECT_TRUE(r.encoded) << r.message;
    EXPECT_GT(std::filesystem::file_size(r.movie), 0u);
  }
}

// ---------------------------------------------------------------------------------------------
// analyze_frame end to end on the hydrostatic column, the writers, and averaging (merging a frame
// with itself keeps every mean and doubles the samples).
TEST(FrameAnalysis, AnalyzeWriteAverage) {
  const double g = 1e-3;
  State st = make_state(4, {0, 0, 0}, {10, 4, 100}, {true, true, false});
  ContactList cl;
  const int K = 10;
  std::int64_t id = 0;
  for (int k = 0; k < K; ++k)
    for (int ix = 0; ix < 2; ++ix)
      for (int iy = 0; iy < 4; ++iy) {
        const Vec3 x{2.5 + 5.0 * ix, 0.5 + iy, 0.5 + k};
        add(st, id, x, {1, 0, 0});
        const double load = (K - k) * g;
        if (k == 0) {
          cl.push_back(floor_contact(id, 0, {x.x - 2, x.y, 0}, {0, 0, 0.5 * load}));
          cl.push_back(floor_contact(id, 1, {x.x + 2, x.y, 0}, {0, 0, 0.5 * load}));
        } else {
          cl.push_back(rod_rod(id, id - 8, {x.x, x.y, x.z - 0.5}, {0, 0, load}, false, 0, false, 0));
        }
        ++id;
      }
  AnalysisParams prm;
  prm.mu = 0.1;
  prm.g = g;
  prm.z0 = 0.0;
  prm.phi0 = 0.3;
  prm.n_bins = 5;
  prm.label = "column";
  State ref = st;
  const FrameAnalysis fa = analyze_frame(st, cl, prm, &ref);
  EXPECT_DOUBLE_EQ(fa.scalars.at("N").mean(), 80.0);
  EXPECT_DOUBLE_EQ(fa.scalars.at("f_out").mean(), 0.0);
  EXPECT_DOUBLE_EQ(fa.scalars.at("h_max").mean(), 9.5);
  EXPECT_NEAR(fa.scalars.at("order_parameter").mean(), 1.0, 1e-12);
  EXPECT_NEAR(fa.scalars.at("floor_load_over_weight").mean(), 1.0, 1e-12);
  EXPECT_NEAR(fa.scalars.at("side_per_rod").mean(), 2.0 * 72 / 80, 1e-12);
  ASSERT_TRUE(fa.strain);
  EXPECT_NEAR(fa.scalars.at("phi").mean(), 80 * st.shape.volume() / (40 * 9.5), 1e-12);

  const auto dir = scratch_dir("frame");
  write_frame_analysis(dir / "settled", fa);
  for (const char* f : {"summary.json", "orientation.csv", "contacts_profile.csv", "forces_profile.csv",
                        "pressure_profile.csv", "sliding_z.csv", "com.csv", "strain.csv"})
    EXPECT_TRUE(std::filesystem::exists(dir / "settled" / f)) << f;
  std::ifstream js(dir / "settled" / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(js);
  EXPECT_DOUBLE_EQ(j["scalars"]["N"].get<double>(), 80.0);
  EXPECT_EQ(j["info"]["label"], "column");
  std::ifstream pc(dir / "settled" / "pressure_profile.csv");
  std::string header;
  std::getline(pc, header);
  EXPECT_EQ(header,
            "h_over_hmax_lo,h_over_hmax_hi,h_over_hmax,sigma_zz,sigma_xx,sigma_yy,hydrostatic,weight_above,"
            "samples");
  std::ifstream sc(dir / "settled" / "strain.csv");
  std::getline(sc, header);
  EXPECT_EQ(header, "id,x_ref,y_ref,z_ref,x,y,z,shear,d2min,neighbors,valid");

  const FrameAnalysis avg = average_frames({fa, fa});
  EXPECT_EQ(avg.frames, 2);
  EXPECT_DOUBLE_EQ(avg.scalars.at("phi").mean(), fa.scalars.at("phi").mean());
  EXPECT_DOUBLE_EQ(avg.scalars.at("phi").n, 2.0);
  EXPECT_DOUBLE_EQ(avg.pressure.value("sigma_zz", 0), fa.pressure.value("sigma_zz", 0));
  EXPECT_DOUBLE_EQ(avg.contacts.value("rods", 0), fa.contacts.value("rods", 0));
  EXPECT_DOUBLE_EQ(avg.orientation.n, 160.0);
  EXPECT_TRUE(avg.com.empty());
  write_frame_analysis(dir / "average", avg);

  write_series_csv(dir / "series.csv", {scalar_row(fa), scalar_row(fa)});
  write_fout_csv(dir / "fout.csv", {count_outside(st, 0, 4)});
  write_meta_json(dir / "meta.json", st, prm);
  std::ifstream ss(dir / "series.csv");
  std::getline(ss, header);
  EXPECT_EQ(header.rfind("time,step,", 0), 0u);
  int rows = 0;
  for (std::string line; std::getline(ss, line);) ++rows;
  EXPECT_EQ(rows, 2);
}

// A random column of 3000 rods (l = 10) rendered in the side and the oblique view: a smoke test
// of the full path (tiles, depth buffer, colour map) with a loose check that the image is mostly
// covered where the column stands; the PNGs are left in the build tree for a look.
TEST(Render, ColumnSnapshot) {
  State st = make_state(10, {0, 0, 0}, {30, 30, 200}, {true, true, false});
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::normal_distribution<double> G;
  for (int i = 0; i < 3000; ++i) {
    Vec3 u{G(rng), G(rng), 0.6 * G(rng)};
    add(st, i, {30 * U(rng), 30 * U(rng), 1 + 90 * U(rng)}, u);
  }
  const auto dir = scratch_dir("snapshot");
  const Image side = render(st, view_side_yz(400));
  write_png(dir / "side.png", side);
  write_png(dir / "oblique.png", render(st, view_oblique(400)));
  std::size_t covered = 0;
  for (std::size_t k = 0; k < side.rgb.size(); k += 3)
    covered += !(side.rgb[k] == 255 && side.rgb[k + 1] == 255);
  EXPECT_GT(covered, side.rgb.size() / 3 / 2);
}

// RunAnalyzer on a synthetic collapse: settled lattice column (reference), then a frame with y
// open where the rods of the top 3 layers moved 20 d beyond y_hi. Expected f = 3 * 8 / 80 at the
// late frame and 0 before; strain only after the reference; every file of docs/analysis.md is
// written; the figure scripts run on the result (if Debian's matplotlib is present).
TEST(RunAnalyzer, SyntheticCollapseAndPlots) {
  const double g = 1e-3;
  State st = make_state(4, {0, 0, 0}, {10, 4, 100}, {true, true, false});
  ContactList cl;
  const int K = 10;
  std::int64_t id = 0;
  for (int k = 0; k < K; ++k)
    for (int ix = 0; ix < 2; ++ix)
      for (int iy = 0; iy < 4; ++iy) {
        const Vec3 x{2.5 + 5.0 * ix + 0.4 * ((k + iy) % 3 - 1), 0.5 + iy,
                     0.5 + k};  // jitter: 3D neighbourhoods
        add(st, id, x, {1, 0, iy * 0.3});
        if (k == 0) {
          cl.push_back(floor_contact(id, 0, {x.x - 2, x.y, 0}, {0, 0, 0.5 * K * g}));
        } else {
          ContactRecord c =
              rod_rod(id, id - 8, {x.x, x.y, x.z - 0.5}, {0, 0, (K - k) * g}, k % 3 == 0, -2, false, 0);
          c.sliding = k > 6;
          cl.push_back(c);
        }
        ++id;
      }
  const auto root = scratch_dir("run");
  AnalysisParams prm;
  prm.mu = 0.1;
  prm.g = g;
  prm.phi0 = 0.3;
  prm.n_bins = 5;
  prm.strain.cutoff = 1.9;
  prm.strain.min_neighbors = 3;
  RunAnalyzer ra(root / "analysis", prm);
  st.time = 0;
  const FrameAnalysis& settled = ra.add_frame(st, cl, "settled");
  EXPECT_FALSE(settled.strain);
  ra.set_reference(st);
  State late = st;
  late.box.periodic[1] = false;
  late.time = 1000;
  for (std::size_t i = 0; i < late.size(); ++i)
    if (late.pos[i].z > K - 3) late.pos[i].y += 20;
  const FrameAnalysis& t1 = ra.add_frame(late, cl, frame_name_for_time(late.time));
  EXPECT_NEAR(t1.scalars.at("f_out").mean(), 24.0 / 80, 1e-15);
  ASSERT_TRUE(t1.strain);
  EXPECT_GT(t1.strain->n_valid, 40u);
  late.time = 2000;
  ra.add_frame(late, {}, "final");
  ra.finish();
  EXPECT_EQ(frame_name_for_time(300.2), "t000300");
  for (const char* f : {"meta.json", "series.csv", "fout.csv", "settled/summary.json", "t001000/strain.csv",
                        "final/com.csv", "t001000/sliding_z.csv"})
    EXPECT_TRUE(std::filesystem::exists(root / "analysis" / f)) << f;
  std::ifstream fo(root / "analysis" / "fout.csv");
  std::string line;
  std::getline(fo, line);
  EXPECT_EQ(line, "time,n,n_out,f");
  std::getline(fo, line);
  EXPECT_EQ(line, "0,80,0,0");
  std::getline(fo, line);
  EXPECT_EQ(line, "1000,80,24,0.3");
  const FrameAnalysis avg =
      write_average(root / "average", "settled", {settled, ra.named_frames().at("settled")});
  EXPECT_EQ(avg.frames, 2);
  EXPECT_TRUE(std::filesystem::exists(root / "average" / "settled" / "contacts_profile.csv"));

  if (std::system("/usr/bin/python3 -c 'import matplotlib' >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "no /usr/bin/python3 with matplotlib";
  const std::string scripts = rodpile::testing::source_dir() + "/scripts/plots/";
  const std::string run = root.string();
  const std::vector<std::pair<std::string, std::string>> figs = {
      {"fig4_fout.py", run + " " + run},
      {"fig6_orientation.py", run + " " + (root / "average" / "settled").string()},
      {"fig7_contacts.py", run},
      {"fig9_forces.py", run + " " + run},
      {"fig10_strain.py", run + " --time 1000"},
      {"fig11_com.py", run + " --times 1000 2000"},
      {"fig12_sliding.py", run + " --frame t001000"},
  };
  for (const auto& [script, args] : figs) {
    const std::string out = (root / (script + ".png")).string();
    const std::string cmd =
        "/usr/bin/python3 " + scripts + script + " " + args + " -o " + out + " >/dev/null";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << cmd;
    EXPECT_TRUE(std::filesystem::exists(out)) << out;
  }
}
