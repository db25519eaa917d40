// The four-lane pair kernel (src/engine/pair_batch.*) against the scalar reference
// pair::eval_pair (src/engine/pair_eval.hpp), which the geometry and contact-law tests check
// against analytic results. The claim under test is exact: every lane the kernel does not mark
// special gives the same bits as the scalar code (force, torques, overlap, spring, sliding flag),
// for every instruction set the kernel is built for. Tolerance: none (bitwise, so -0 != +0).
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include "engine/pair_batch.hpp"

using namespace rodpile;
using namespace rodpile::pair;

namespace {

struct Case {
  RodKin a, b;
  Vec3 xi;
};

std::uint64_t bits(double x) { return std::bit_cast<std::uint64_t>(x); }

bool same(const Vec3& p, double x, double y, double z) {
  return bits(p.x) == bits(x) && bits(p.y) == bits(y) && bits(p.z) == bits(z);
}

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  for (;;) {
    const Vec3 v{g(rng), g(rng), g(rng)};
    const double n = norm(v);
    if (n > 1e-3) return v / n;
  }
}

/// Random pairs with centres within reach (|dcom| < 2h + d), random motion and springs: zero
/// springs, small ones, ones long enough to hit the Coulomb caps, ones along the future normal.
std::vector<Case> random_cases(double h, int count, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const double reach = 2.0 * h + 1.0;
  std::vector<Case> out;
  while (static_cast<int>(out.size()) < count) {
    Case c;
    c.a.x = {50 * uni(rng), 50 * uni(rng), 50 * uni(rng)};
    Vec3 off{uni(rng), uni(rng), uni(rng)};
    // Most pairs near contact: rods closer than reach, spheres within 1.2 d.
    off = off * (h == 0.0 ? 1.2 / std::sqrt(3.0) : reach / std::sqrt(3.0));
    c.b.x = c.a.x - off;
    c.a.u = random_unit(rng);
    c.b.u = random_unit(rng);
    c.a.v = 0.1 * Vec3{uni(rng), uni(rng), uni(rng)};
    c.b.v = 0.1 * Vec3{uni(rng), uni(rng), uni(rng)};
    c.a.w = 0.05 * Vec3{uni(rng), uni(rng), uni(rng)};
    c.b.w = 0.05 * Vec3{uni(rng), uni(rng), uni(rng)};
    switch (out.size() % 4) {
      case 0:
        c.xi = {};
        break;
      case 1:
        c.xi = 1e-3 * Vec3{uni(rng), uni(rng), uni(rng)};
        break;
      case 2:
        c.xi = Vec3{uni(rng), uni(rng), uni(rng)};
        break;  // beyond the cap: slides
      default:
        c.xi = 0.1 * random_unit(rng);
        break;
    }
    if (norm2(off) >= reach * reach) continue;  // the caller's cheap reject
    out.push_back(c);
  }
  return out;
}

struct Tally {
  int touching = 0, apart = 0, sliding = 0, special = 0;
};

/// Runs the cases through the kernel in batches of `chunk` lanes (a last partial batch pads) and
/// compares each lane with the scalar reference.
Tally check(const std::vector<Case>& cases, double h, const ContactParams& p, double dt, BatchIsa isa,
            int chunk) {
  Tally t;
  PairBatch b;
  std::size_t next = 0;
  while (next < cases.size()) {
    b.m = 0;
    const std::size_t first = next;
    while (b.m < chunk && next < cases.size()) {
      const Case& c = cases[next];
      b.push(static_cast<std::int32_t>(next), c.a, c.b, c.a.x - c.b.x, c.xi);
      ++next;
    }
    eval_pair_batch(b, p, h, 1.0, dt, isa);
    for (int k = 0; k < b.m; ++k) {
      const Case& c = cases[first + k];
      EXPECT_EQ(b.q[k], static_cast<std::int32_t>(first + k));
      Vec3 xi = c.xi;
      const PairEval e = eval_pair(c.a, c.b, c.a.x - c.b.x, h, 1.0, p, xi, dt);
      if (b.special[k]) {
        ++t.special;
        continue;
      }
      EXPECT_EQ(b.touching[k] != 0, e.touching) << "lane " << k << " of case " << first + k;
      if (!e.touching) {
        ++t.apart;
        continue;
      }
      ++t.touching;
      t.sliding += e.cf.sliding;
      EXPECT_EQ(bits(b.overlap[k]), bits(e.overlap)) << "case " << first + k;
      EXPECT_EQ(b.sliding[k] != 0, e.cf.sliding) << "case " << first + k;
      EXPECT_TRUE(same(e.f, b.f[0][k], b.f[1][k], b.f[2][k])) << "force, case " << first + k;
      EXPECT_TRUE(same(e.ti, b.ti[0][k], b.ti[1][k], b.ti[2][k])) << "torque on i, case " << first + k;
      EXPECT_TRUE(same(e.tj, b.tj[0][k], b.tj[1][k], b.tj[2][k])) << "torque on j, case " << first + k;
      EXPECT_TRUE(same(xi, b.xi[0][k], b.xi[1][k], b.xi[2][k])) << "spring, case " << first + k;
    }
  }
  return t;
}

std::vector<BatchIsa> isas() {
  std::vector<BatchIsa> v{BatchIsa::kBaseline};
  if (batch_isa_available(BatchIsa::kAvx2)) v.push_back(BatchIsa::kAvx2);
  return v;
}

}  // namespace

TEST(PairBatch, RandomPairsGiveTheScalarBits) {
  ContactParams clip;  // defaults: clip_normal, mu = 0.1
  ContactParams noclip = clip;
  noclip.clip_normal = false;
  noclip.mu = 0.5;
  noclip.cn = 2.0;
  for (const double h : {0.0, 0.5, 5.0, 20.0}) {
    const std::vector<Case> cases = random_cases(h, 6000, 17 + static_cast<std::uint64_t>(h));
    for (const BatchIsa isa : isas()) {
      for (const ContactParams& p : {clip, noclip}) {
        for (const double dt : {0.01, 0.0}) {
          // 64 lanes per batch, and 37 so that every batch ends in a padded group.
          for (const int chunk : {PairBatch::kCap, 37}) {
            SCOPED_TRACE(testing::Message() << "h = " << h << ", isa " << batch_isa_name(isa) << ", clip "
                                            << p.clip_normal << ", dt " << dt << ", chunk " << chunk);
            const Tally t = check(cases, h, p, dt, isa, chunk);
            // The sample must exercise both outcomes and the Coulomb cap.
            EXPECT_GT(t.touching, 150);
            EXPECT_GT(t.sliding, 50);
            if (h > 0.0) {
              EXPECT_GT(t.apart, 100);
            } else {
              EXPECT_EQ(t.apart, 0);  // spheres: centres closer than d always touch
            }
            EXPECT_EQ(t.special, 0);  // random axes are never within 1e-6 rad of parallel
          }
        }
      }
    }
  }
}

TEST(PairBatch, ParallelAndCrossingLanesGoToTheScalarPath) {
  // Rods of l = 10 (h = 5). Exactly parallel, antiparallel, 1e-8 rad apart: the near-parallel
  // blend (sin < 1e-6) is scalar-only. Crossing backbones (r = 0): crossing_normal is scalar-only.
  // Just outside the blend window (2e-6 rad) the lane is the kernel's and matches the scalar bits.
  const double h = 5.0;
  const Vec3 ex{1, 0, 0}, ey{0, 1, 0};
  const auto rod = [](Vec3 x, Vec3 u) {
    RodKin r;
    r.x = x;
    r.u = u;
    r.v = {0.01, -0.02, 0.03};
    r.w = {0.001, 0.002, -0.003};
    return r;
  };
  const auto tilted = [&](double angle) { return Vec3{std::cos(angle), std::sin(angle), 0.0}; };
  std::vector<Case> special_cases = {
      {rod({0, 0, 0}, ex), rod({1, 0.5, 0.3}, ex), {}},
      {rod({0, 0, 0}, ex), rod({1, 0.5, 0.3}, -1.0 * ex), {0.01, 0, 0}},
      {rod({0, 0, 0}, ex), rod({1, 0.2, 0.7}, tilted(1e-8)), {}},
      {rod({0, 0, 0}, ex), rod({0, 0, 0}, ey), {}},
  };
  std::vector<Case> kernel_cases = {
      {rod({0, 0, 0}, ex), rod({1, 0.2, 0.7}, tilted(2e-6)), {}},
      {rod({0, 0, 0}, ex), rod({1, 0.2, 0.7}, tilted(-3e-6)), {0, 0.02, 0}},
      {rod({0, 0, 0}, ex), rod({0.5, 0.1, 0.9}, ey), {}},
  };
  ContactParams p;
  for (const BatchIsa isa : isas()) {
    SCOPED_TRACE(batch_isa_name(isa));
    PairBatch b;
    for (const Case& c : special_cases) b.push(0, c.a, c.b, c.a.x - c.b.x, c.xi);
    eval_pair_batch(b, p, h, 1.0, 0.01, isa);
    for (int k = 0; k < b.m; ++k) EXPECT_NE(b.special[k], 0) << "case " << k;
    const Tally t = check(kernel_cases, h, p, 0.01, isa, PairBatch::kCap);
    EXPECT_EQ(t.special, 0);
    EXPECT_EQ(t.touching, 3);
  }
}

TEST(PairBatch, TheEngineRunsTheBestAvailableInstructionSet) {
  EXPECT_TRUE(batch_isa_available(BatchIsa::kBaseline));
  EXPECT_TRUE(batch_isa_available(batch_isa()));
#if defined(__x86_64__) && defined(__GNUC__)
  if (__builtin_cpu_supports("avx2") && std::getenv("RODPILE_ISA") == nullptr) {
    EXPECT_EQ(batch_isa(), BatchIsa::kAvx2);
  }
#endif
}
