// The four-lane rod pass (src/engine/rod_pass.*) against its scalar reference rodpass::rod_record,
// which the integrator tests (test_dynamics.cpp: free rotation, energy, momentum) check against
// analytic results. The claim under test is exact: for every rod, whichever lane or path it
// takes (the vector lanes, the libm and wrap fallbacks, the tail of a range), the pass writes the
// same bits as rod_record (position, image, velocity, momentum, quaternion, the rod record and
// the backbone displacement), for every instruction set it is built for. Tolerance: none.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "engine/rod_pass.hpp"

using namespace rodpile;
using namespace rodpile::rodpass;

namespace {

bool same_bits(const void* a, const void* b, std::size_t n) { return std::memcmp(a, b, n) == 0; }

Quat random_quat(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  const Quat q{g(rng), g(rng), g(rng), g(rng)};
  return normalized(q);
}

/// n rods in a box [0, 20)^2 x [0, 40) (periodic in x and y, or in all three), with forces and
/// torques of a step: most rods well inside and slowly turning; some within a step of a wall
/// (the drift takes them out: a wrap), some spinning fast enough for libm's sin and cos, some at
/// rest (a zero rotation), one with a NaN momentum.
State random_state(double length, int n, bool periodic_z, std::uint64_t seed, std::vector<Vec3>& f,
                   std::vector<Vec3>& t, std::vector<Vec3>& ref_x, std::vector<Vec3>& ref_u) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::normal_distribution<double> g;
  State st;
  st.shape = RodShape::uniform(1.0, length, 1.0);
  st.box.lo = {0, 0, 0};
  st.box.hi = {20, 20, 40};
  st.box.periodic = {true, true, periodic_z};
  f.clear();
  t.clear();
  ref_x.clear();
  ref_u.clear();
  for (int i = 0; i < n; ++i) {
    Vec3 x{20 * uni(rng), 20 * uni(rng), 40 * uni(rng)};
    const int kind = i % 11;
    if (kind == 3) x.x = 20 - 1e-4 * uni(rng);  // at the upper x wall
    if (kind == 5) x.y = 1e-4 * uni(rng);       // at the lower y wall
    if (kind == 7) x.z = 40 - 1e-4 * uni(rng);  // at the upper z wall (periodic or not)
    st.add_rod(i, x, random_quat(rng));
    st.vel.back() = {0.3 * g(rng), 0.3 * g(rng), 0.3 * g(rng)};
    if (kind == 3) st.vel.back().x = 1.0;
    if (kind == 5) st.vel.back().y = -1.0;
    if (kind == 7) st.vel.back().z = 1.0;
    Vec3 L{0.05 * g(rng), 0.05 * g(rng), 0.05 * g(rng)};
    if (kind == 9) L = L * 400.0;  // a half-angle beyond kSmallHalfAngle at dt = 0.01
    if (kind == 10) L = Vec3{};    // no rotation at all
    st.angmom.back() = L;
    f.push_back({g(rng), g(rng), g(rng)});
    t.push_back({0.1 * g(rng), 0.1 * g(rng), 0.1 * g(rng)});
    // The build's reference: somewhat displaced, across a periodic wall now and then.
    Vec3 rx = x + Vec3{0.3 * g(rng), 0.3 * g(rng), 0.3 * g(rng)};
    if (i % 13 == 0) rx.x += 20;
    ref_x.push_back(rx);
    ref_u.push_back(axis_of(random_quat(rng)));
  }
  if (n > 17) st.angmom[17].y = std::numeric_limits<double>::quiet_NaN();
  return st;
}

void expect_same(const State& want, const State& got, const std::vector<pair::RodKin>& kw,
                 const std::vector<pair::RodKin>& kg, const std::vector<double>& dw,
                 const std::vector<double>& dg, std::size_t k0, std::size_t k1) {
  for (std::size_t k = k0; k < k1; ++k) {
    SCOPED_TRACE(testing::Message() << "rod " << k);
    EXPECT_TRUE(same_bits(&want.pos[k], &got.pos[k], sizeof(Vec3)));
    EXPECT_TRUE(same_bits(&want.vel[k], &got.vel[k], sizeof(Vec3)));
    EXPECT_TRUE(same_bits(&want.angmom[k], &got.angmom[k], sizeof(Vec3)));
    EXPECT_TRUE(same_bits(&want.quat[k], &got.quat[k], sizeof(Quat)));
    EXPECT_EQ(want.image[k], got.image[k]);
    EXPECT_TRUE(same_bits(&kw[k], &kg[k], sizeof(pair::RodKin)));
    EXPECT_TRUE(same_bits(&dw[k], &dg[k], sizeof(double)));
  }
}

std::vector<pair::BatchIsa> isas() {
  std::vector<pair::BatchIsa> out{pair::BatchIsa::kBaseline};
  if (pair::batch_isa_available(pair::BatchIsa::kAvx2)) out.push_back(pair::BatchIsa::kAvx2);
  if (pair::batch_isa_available(pair::BatchIsa::kAvx512)) out.push_back(pair::BatchIsa::kAvx512);
  return out;
}

}  // namespace

TEST(RodPass, EveryRodHasTheBitsOfTheScalarReference) {
  int wraps = 0, fast = 0;
  for (const double length : {0.0, 10.0, 40.0}) {
    for (const bool periodic_z : {false, true}) {
      for (const bool with_drift : {true, false}) {
        for (const pair::BatchIsa isa : isas()) {
          SCOPED_TRACE(testing::Message() << "l = " << length << ", periodic z " << periodic_z << ", drift "
                                          << with_drift << ", isa " << pair::batch_isa_name(isa));
          std::vector<Vec3> f, t, rx, ru;
          const int n = 203;  // not a multiple of four: a scalar tail
          const State st0 =
              random_state(length, n, periodic_z, 7 + static_cast<std::uint64_t>(length), f, t, rx, ru);
          const pair::MinImage mi(st0.box);
          const double h = st0.shape.half_length();
          const Drift g{0.01, 0.005, 1.0 / st0.shape.mass, 1.0 / st0.shape.inertia_perp,
                        1.0 / st0.shape.inertia_axial - 1.0 / st0.shape.inertia_perp};
          const Drift* drift = with_drift ? &g : nullptr;
          const double limit = 0.2;

          State want = st0;
          std::vector<pair::RodKin> kw(n);
          std::vector<double> dw(n);
          const RodPassArrays aw{&want, f.data(), t.data(), rx.data(), ru.data(), kw.data(), dw.data()};
          // Two ranges, the second starting off the four-rod grid (as no caller does, but may).
          const std::size_t split = 101;
          bool moved_want[2] = {false, false};
          for (std::size_t k = 0; k < static_cast<std::size_t>(n); ++k) {
            rod_record(aw, k, drift, mi, h);
            if (!(dw[k] <= limit)) moved_want[k < split ? 0 : 1] = true;
          }
          State got = st0;
          std::vector<pair::RodKin> kg(n);
          std::vector<double> dg(n, -1.0);
          const RodPassArrays ag{&got, f.data(), t.data(), rx.data(), ru.data(), kg.data(), dg.data()};
          EXPECT_EQ(rod_pass(ag, 0, split, drift, mi, h, limit, isa), moved_want[0]);
          EXPECT_EQ(rod_pass(ag, split, n, drift, mi, h, limit, isa), moved_want[1]);
          expect_same(want, got, kw, kg, dw, dg, 0, n);
          if (with_drift) {
            for (int k = 0; k < n; ++k) {
              if (want.image[k] != st0.image[k]) ++wraps;
              if (0.5 * g.dt * g.inv_iperp * norm(want.angmom[k]) > kSmallHalfAngle) ++fast;
            }
          }
        }
      }
    }
  }
  // The fallbacks were exercised: rods wrapped, rods turned by libm.
  EXPECT_GT(wraps, 20);
  EXPECT_GT(fast, 20);
}

TEST(RodPass, MovedFlagsOnlyForRodsPastTheLimit) {
  // A range whose rods all stay within the limit, then the same with one rod past it, and one NaN.
  std::vector<Vec3> f, t, rx, ru;
  State st = random_state(10.0, 64, false, 3, f, t, rx, ru);
  for (std::size_t k = 0; k < st.size(); ++k) {
    st.angmom[k] = Vec3{};
    rx[k] = st.pos[k];
    ru[k] = st.axis(k);
  }
  const pair::MinImage mi(st.box);
  std::vector<pair::RodKin> kin(st.size());
  std::vector<double> disp(st.size());
  const RodPassArrays a{&st, f.data(), t.data(), rx.data(), ru.data(), kin.data(), disp.data()};
  for (const pair::BatchIsa isa : isas()) {
    EXPECT_FALSE(rod_pass(a, 0, st.size(), nullptr, mi, st.shape.half_length(), 0.2, isa));
    for (std::size_t k = 0; k < st.size(); ++k) EXPECT_EQ(disp[k], 0.0);
    rx[37].z += 0.25;  // 0.25 > limit 0.2: moved
    EXPECT_TRUE(rod_pass(a, 0, st.size(), nullptr, mi, st.shape.half_length(), 0.2, isa));
    EXPECT_DOUBLE_EQ(disp[37], 0.25);
    rx[37].z -= 0.25;
    rx[38].x = std::numeric_limits<double>::quiet_NaN();  // NaN: moved (rebuild, which reports it)
    EXPECT_TRUE(rod_pass(a, 0, st.size(), nullptr, mi, st.shape.half_length(), 0.2, isa));
    rx[38].x = st.pos[38].x;
  }
}
