// The four-lane pair kernel (src/engine/pair_batch.*) against the scalar reference
// pair::eval_pair (src/engine/pair_eval.hpp), which the geometry and contact-law tests check
// against analytic results. The claim under test is exact: every lane the kernel does not mark
// special gives the same bits as the scalar code (force, torques, overlap, spring, sliding flag),
// for every instruction set the kernel is built for. Tolerance: none (bitwise, so -0 != +0).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <random>
#include <string>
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

/// Random pairs, most with centres within reach (|dcom| < 2h + d), some beyond it (the kernel's
/// own reject), with random motion and springs: zero springs, small ones, ones long enough to hit
/// the Coulomb caps, ones along the future normal. With a periodic box, rod j is moved by a
/// random number of box lengths (the kernel's minimum image must bring it back).
std::vector<Case> random_cases(double h, int count, std::uint64_t seed, const Box& box) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  std::uniform_int_distribution<int> shift(-2, 2);
  const double reach = 2.0 * h + 1.0;
  std::vector<Case> out;
  while (static_cast<int>(out.size()) < count) {
    Case c;
    c.a.x = {50 * uni(rng), 50 * uni(rng), 50 * uni(rng)};
    Vec3 off{uni(rng), uni(rng), uni(rng)};
    // Most pairs near contact: rods closer than reach, spheres within 1.2 d; one in eight beyond.
    const double scale = out.size() % 8 == 7 ? 1.6 * reach : (h == 0.0 ? 1.2 : reach);
    off = off * (scale / std::sqrt(3.0));
    c.b.x = c.a.x - off;
    for (int k = 0; k < 3; ++k)
      if (box.periodic[k]) c.b.x[k] += shift(rng) * box.length(k);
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
    out.push_back(c);
  }
  return out;
}

struct Tally {
  int touching = 0, apart = 0, sliding = 0, special = 0, damping_cap = 0, opening = 0;
};

bool same(const Vec3& a, const Vec3& b) { return same(a, b.x, b.y, b.z); }

/// The engine's arrays for the cases: case c is pair c of rods 2c and 2c + 1; its gather entries
/// are scattered (pair c owns entries perm[2c], perm[2c + 1] of a shuffled set). Every second pair
/// starts in contact, so that pairs found apart must be opened; all gather entries start at a
/// sentinel, so that a missing or stray store shows.
struct Arrays {
  std::vector<RodKin> kin;
  std::vector<PairData> pdat;
  std::vector<std::uint8_t> pact;
  std::vector<PairIdx> epos;
  std::vector<GatherEntry> gout;
  std::vector<double> pslip;
  explicit Arrays(const std::vector<Case>& cases) {
    const std::size_t n = cases.size();
    std::vector<std::int32_t> perm(2 * n);
    for (std::size_t e = 0; e < 2 * n; ++e) perm[e] = static_cast<std::int32_t>(e);
    std::shuffle(perm.begin(), perm.end(), std::mt19937_64(5));
    for (std::size_t c = 0; c < n; ++c) {
      kin.push_back(cases[c].a);
      kin.push_back(cases[c].b);
      pdat.push_back({cases[c].xi, 0.25});
      pact.push_back(c % 2 == 0 ? kInContact : 0);
      pslip.push_back(c % 2 == 0 ? 0.375 : 0.0);  // slip accumulated before this step
      epos.push_back({perm[2 * c], perm[2 * c + 1]});
    }
    gout.assign(2 * n, GatherEntry{{7, 7, 7}, {7, 7, 7}});
  }
  PairArrays view() { return {kin.data(), pdat.data(), pact.data(), epos.data(), gout.data(), pslip.data()}; }
};

/// Runs the cases through the kernel in batches of `chunk` lanes (a last partial batch pads) and
/// compares what it wrote for each pair with the scalar reference and the stores it implies.
Tally check(const std::vector<Case>& cases, double h, const ContactParams& p, double dt, BatchIsa isa,
            int chunk, const Box& box) {
  Tally t;
  const MinImage mi(box);
  Arrays arr(cases);
  const PairArrays view = arr.view();
  PairBatch b;
  for (std::size_t next = 0; next < cases.size();) {
    while (b.m < chunk && next < cases.size()) {
      const auto q = static_cast<std::int32_t>(next++);
      b.push(q, 2 * q, 2 * q + 1);
    }
    eval_pair_batch(b, view, mi, p, h, 1.0, dt, isa);
    EXPECT_EQ(b.m, 0);
  }
  t.special = static_cast<int>(b.scalar);
  double worst = 0;
  for (std::size_t c = 0; c < cases.size(); ++c) {
    Vec3 xi = cases[c].xi;
    const PairEval e = eval_pair(cases[c].a, cases[c].b, h, 1.0, mi, p, xi, dt);
    const PairData& pd = arr.pdat[c];
    const GatherEntry& gi = arr.gout[arr.epos[c].i];
    const GatherEntry& gj = arr.gout[arr.epos[c].j];
    if (!e.touching) {
      ++t.apart;
      if (c % 2 == 0) {  // was in contact: opened
        EXPECT_TRUE(same(pd.xi, Vec3{}) && pd.overlap == 0.0 && arr.pact[c] == 0) << "case " << c;
        EXPECT_TRUE(same(gi.f, Vec3{}) && same(gi.t, Vec3{}) && same(gj.f, Vec3{}) && same(gj.t, Vec3{}))
            << "case " << c;
        EXPECT_EQ(arr.pslip[c], 0.0) << "an opened contact's slip starts again, case " << c;
      } else {  // was apart: untouched
        EXPECT_TRUE(same(pd.xi, cases[c].xi) && pd.overlap == 0.25 && arr.pact[c] == 0) << "case " << c;
        EXPECT_TRUE(same(gi.f, Vec3{7, 7, 7}) && same(gj.t, Vec3{7, 7, 7})) << "case " << c;
      }
      continue;
    }
    ++t.touching;
    t.sliding += e.cf.sliding;
    t.damping_cap += e.cf.sliding && !e.cf.spring_cap;
    t.opening += e.cf.opening;
    worst = std::max(worst, e.overlap);
    EXPECT_EQ(bits(pd.overlap), bits(e.overlap)) << "case " << c;
    EXPECT_EQ(arr.pact[c], state_bits(e.cf)) << "case " << c;
    const double slip0 = c % 2 == 0 ? 0.375 : 0.0;
    EXPECT_EQ(bits(arr.pslip[c]), bits(e.cf.slip > 0.0 ? slip0 + e.cf.slip : slip0)) << "slip, case " << c;
    EXPECT_TRUE(same(pd.xi, xi)) << "spring, case " << c;
    EXPECT_TRUE(same(gi.f, e.f)) << "force on i, case " << c;
    EXPECT_TRUE(same(gi.t, e.ti)) << "torque on i, case " << c;
    EXPECT_TRUE(same(gj.f, -e.f)) << "force on j, case " << c;
    EXPECT_TRUE(same(gj.t, e.tj)) << "torque on j, case " << c;
  }
  EXPECT_EQ(bits(b.worst), bits(worst));
  return t;
}

/// An open box, and one periodic in x and y (lengths 90 and 110 d: above 2(l + d + skin) for
/// h <= 20) and open in z.
std::vector<Box> boxes() {
  Box open;
  open.lo = {-1000, -1000, -1000};
  open.hi = {1000, 1000, 1000};
  open.periodic = {false, false, false};
  Box periodic = open;
  periodic.lo = {-45, -55, -1000};
  periodic.hi = {45, 55, 1000};
  periodic.periodic = {true, true, false};
  return {open, periodic};
}

std::vector<BatchIsa> isas() {
  std::vector<BatchIsa> v{BatchIsa::kBaseline};
  if (batch_isa_available(BatchIsa::kAvx2)) v.push_back(BatchIsa::kAvx2);
  if (batch_isa_available(BatchIsa::kAvx512)) v.push_back(BatchIsa::kAvx512);
  return v;
}

}  // namespace

TEST(PairBatch, RandomPairsGiveTheScalarBits) {
  ContactParams clip;  // defaults: clip_normal, mu = 0.1
  ContactParams noclip = clip;
  noclip.clip_normal = false;
  noclip.mu = 0.5;
  noclip.cn = 2.0;
  ContactParams lammps = noclip;  // the other Coulomb rule, with clipping
  lammps.clip_normal = true;
  lammps.coulomb = CoulombRule::lammps;
  for (const double h : {0.0, 0.5, 5.0, 20.0}) {
    for (const Box& box : boxes()) {
      const std::vector<Case> cases = random_cases(h, 6000, 17 + static_cast<std::uint64_t>(h), box);
      for (const BatchIsa isa : isas()) {
        for (const ContactParams& p : {clip, noclip, lammps}) {
          for (const double dt : {0.01, 0.0}) {
            // 64 lanes per batch, and 37 so that every batch ends in a padded group.
            for (const int chunk : {PairBatch::kCap, 37}) {
              SCOPED_TRACE(testing::Message()
                           << "h = " << h << ", periodic " << box.periodic[0] << ", isa "
                           << batch_isa_name(isa) << ", clip " << p.clip_normal << ", rule "
                           << static_cast<int>(p.coulomb) << ", dt " << dt << ", chunk " << chunk);
              const Tally t = check(cases, h, p, dt, isa, chunk, box);
              // The sample must exercise both outcomes (one case in eight is out of reach) and
              // the Coulomb cap.
              EXPECT_GT(t.touching, 100);
              EXPECT_GT(t.sliding, 30);
              EXPECT_GT(t.apart, 300);
              // and the three kinds of flagged contact: spring over the cap, damping over it, opening
              EXPECT_GT(t.sliding - t.damping_cap, 10);
              EXPECT_GT(t.damping_cap, 10);
              if (p.clip_normal) {
                EXPECT_GT(t.opening, 3);
              }
              EXPECT_EQ(t.special, 0);  // random axes are never within 1e-6 rad of parallel
            }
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
  const Box box = boxes()[0];
  for (const BatchIsa isa : isas()) {
    SCOPED_TRACE(batch_isa_name(isa));
    // Every special lane goes to eval_pair (counted) and stores what it gives.
    const Tally s = check(special_cases, h, p, 0.01, isa, PairBatch::kCap, box);
    EXPECT_EQ(s.special, 4);
    EXPECT_EQ(s.touching, 4);
    const Tally t = check(kernel_cases, h, p, 0.01, isa, PairBatch::kCap, box);
    EXPECT_EQ(t.special, 0);
    EXPECT_EQ(t.touching, 3);
  }
}

TEST(PairBatch, TheEngineRunsTheBestAvailableInstructionSet) {
  EXPECT_TRUE(batch_isa_available(BatchIsa::kBaseline));
  EXPECT_TRUE(batch_isa_available(batch_isa()));
#if defined(__x86_64__) && defined(__GNUC__)
  if (std::getenv("RODPILE_ISA") == nullptr) {
    const bool avx512 = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512bw");
    if (avx512) {
      EXPECT_EQ(batch_isa(), BatchIsa::kAvx512);
    } else if (__builtin_cpu_supports("avx2")) {
      EXPECT_EQ(batch_isa(), BatchIsa::kAvx2);
    }
  }
#endif
}

// skip_filter against its definition, for every instruction set: pair q is skipped exactly when
// gap0[q] > (disp[i] + disp[j]) + margin (NaN never skips), the others come out in order, and a
// skipped pair marked in contact is opened while every other pair is left alone. Ranges of every
// length 0..40 from unaligned starts cover the vector groups and their scalar tails. Tolerance:
// none (the candidate lists and the arrays must be identical).
TEST(PairBatch, SkipFilterKeepsExactlyThePairsThatMayTouch) {
  std::mt19937_64 rng(11);
  constexpr int kRods = 200, kPairs = 400;
  std::uniform_int_distribution<int> rod(0, kRods - 1);
  std::uniform_real_distribution<double> U(0, 1);
  std::vector<PairIdx> pij(kPairs);
  std::vector<double> gap0(kPairs), disp(kRods);
  for (auto& p : pij) {
    p.i = rod(rng);
    p.j = rod(rng);
  }
  for (double& g : gap0) g = -0.1 + 0.6 * U(rng);
  for (double& x : disp) x = 0.3 * U(rng);
  disp[3] = std::nan("");  // a NaN displacement: its pairs are candidates (the build reports it)
  gap0[5] = std::nan("");
  for (int q = 0; q < 8; ++q) gap0[20 + q] = disp[pij[20 + q].i] + disp[pij[20 + q].j] + 1e-9;  // ties
  const double margin = 1e-9;
  for (const BatchIsa isa : isas()) {
    SCOPED_TRACE(batch_isa_name(isa));
    int cases = 0, kept = 0, opened = 0;
    for (int len = 0; len <= 40; ++len) {
      for (const int q0 : {0, 3, 101, kPairs - len}) {
        const int q1 = q0 + len;
        // every third pair in contact, with a marked spring and gather entries
        std::vector<std::uint8_t> pact(kPairs);
        std::vector<PairData> pdat(kPairs, PairData{{1, 2, 3}, 0.5});
        std::vector<PairIdx> epos(kPairs);
        std::vector<GatherEntry> gout(2 * kPairs, GatherEntry{{7, 7, 7}, {7, 7, 7}});
        for (int q = 0; q < kPairs; ++q) {
          pact[q] = q % 3 == 0 ? kInContact : 0;
          epos[q] = {2 * q, 2 * q + 1};
        }
        std::vector<double> pslip(kPairs, 0.5);
        const PairArrays a{nullptr, pdat.data(), pact.data(), epos.data(), gout.data(), pslip.data()};
        const std::size_t room = static_cast<std::size_t>(len + kFilterSlack);
        std::vector<std::int32_t> cq(room, -1), ci(room, -1), cj(room, -1);
        const int nc = skip_filter(a, pij.data(), gap0.data(), disp.data(), margin, q0, q1,
                                   {cq.data(), ci.data(), cj.data()}, isa);
        std::vector<std::int32_t> want;
        for (int q = 0; q < kPairs; ++q) {
          const bool in_range = q >= q0 && q < q1;
          const bool skip = gap0[q] > disp[pij[q].i] + disp[pij[q].j] + margin;
          if (in_range && !skip) want.push_back(q);
          const bool open = in_range && skip && q % 3 == 0;
          opened += open;
          EXPECT_EQ(pact[q], open || q % 3 != 0 ? 0 : kInContact) << "pair " << q;
          const double expect_overlap = open ? 0.0 : 0.5;
          EXPECT_EQ(pdat[q].overlap, expect_overlap) << "pair " << q;
          EXPECT_EQ(pslip[q], open ? 0.0 : 0.5) << "pair " << q;  // an opened pair's slip is dropped
          if (open) {
            EXPECT_TRUE(same(gout[2 * q].f, Vec3{}) && same(gout[2 * q + 1].t, Vec3{})) << "pair " << q;
          } else {
            EXPECT_TRUE(same(gout[2 * q].f, Vec3{7, 7, 7})) << "pair " << q;
          }
        }
        ASSERT_EQ(nc, static_cast<int>(want.size())) << "q0 " << q0 << ", q1 " << q1;
        EXPECT_TRUE(std::equal(want.begin(), want.end(), cq.begin())) << "q0 " << q0 << ", q1 " << q1;
        for (int c = 0; c < nc; ++c) {  // and each survivor's rods
          EXPECT_EQ(ci[c], pij[cq[c]].i) << "candidate " << c;
          EXPECT_EQ(cj[c], pij[cq[c]].j) << "candidate " << c;
        }
        ++cases;
        kept += nc;
      }
    }
    // Both outcomes occur, and contacts are opened: the cases test something.
    EXPECT_EQ(cases, 41 * 4);
    EXPECT_GT(kept, 0);
    EXPECT_GT(opened, 0);
  }
}

// stage_in_reach against its definition, for every instruction set: the candidates that are not
// out_of_reach(mi(x_i - x_j), h, d) are staged in order (with their rods), those out of reach and
// marked in contact are opened, the others are left alone, and each call returns at the end or
// with less than a whole group's room left. Centres in a box periodic in x and y, some beyond
// one image; one NaN centre and one beyond 2^51 box lengths (the AVX-512 variant's scalar
// fallback, lanes::nearest_int's std::nearbyint in the AVX2 one). Tolerance: none.
TEST(PairBatch, StageInReachStagesExactlyThePairsWithinReach) {
  std::mt19937_64 rng(13);
  constexpr int kRods = 300, kPairs = 3000;
  std::uniform_real_distribution<double> U(0, 1);
  Box box;
  box.lo = {0, 0, -50};
  box.hi = {6, 7, 50};
  box.periodic = {true, true, false};
  const MinImage mi(box);
  // Rod k at x = 0.3 k (wrapping around the box several times), y and z within 1.5: partners a
  // few indices apart are about as often within reach as not.
  std::vector<RodKin> kin(kRods);
  for (int k = 0; k < kRods; ++k)
    kin[k].x = {-6 + 0.3 * k, 7 * std::floor(3 * U(rng)) + 1.5 * U(rng), 1.5 * U(rng)};
  kin[7].x.y = std::nan("");
  kin[8].x.x = 1e17;
  std::uniform_int_distribution<int> rod(0, kRods - 8), step(1, 6);
  std::vector<PairIdx> pij(kPairs);
  for (PairIdx& p : pij) {
    p.i = rod(rng);
    p.j = p.i + step(rng);
  }
  for (int q = 0; q < 40; ++q) pij[q] = {7, rod(rng)};
  for (int q = 40; q < 80; ++q) pij[q] = {rod(rng), 8};
  std::vector<std::int32_t> cand, cand_i, cand_j;
  for (int q = 0; q < kPairs; ++q)
    if (U(rng) < 0.7) {
      cand.push_back(q);
      cand_i.push_back(pij[q].i);
      cand_j.push_back(pij[q].j);
    }
  const int nc = static_cast<int>(cand.size());
  const Candidates cs{cand.data(), cand_i.data(), cand_j.data()};
  for (const double h : {0.0, 0.3}) {
    for (const BatchIsa isa : isas()) {
      SCOPED_TRACE(std::string(batch_isa_name(isa)) + ", h " + std::to_string(h));
      std::vector<std::uint8_t> pact(kPairs);
      std::vector<PairData> pdat(kPairs, PairData{{1, 2, 3}, 0.5});
      std::vector<PairIdx> epos(kPairs);
      std::vector<GatherEntry> gout(2 * kPairs);
      for (int q = 0; q < kPairs; ++q) {
        pact[q] = q % 3 == 0 ? kInContact : 0;
        epos[q] = {2 * q, 2 * q + 1};
      }
      std::vector<double> pslip(kPairs, 0.5);
      const PairArrays a{kin.data(), pdat.data(), pact.data(), epos.data(), gout.data(), pslip.data()};
      std::vector<std::array<std::int32_t, 3>> staged;
      PairBatch b;
      int calls = 0;
      for (int c = 0; c < nc;) {
        c = stage_in_reach(b, a, cs, c, nc, mi, h, 1.0, isa);
        ++calls;
        EXPECT_TRUE(c == nc || b.m > PairBatch::kCap - kReachGroup) << "c " << c << ", m " << b.m;
        for (int k = 0; k < b.m; ++k) staged.push_back({b.q[k], b.i[k], b.j[k]});
        b.m = 0;  // as a flush
      }
      std::vector<std::array<std::int32_t, 3>> want;
      int opened = 0;
      for (const std::int32_t q : cand) {
        const PairIdx p = pij[q];
        const bool far = out_of_reach(mi(kin[p.i].x - kin[p.j].x), h, 1.0);
        if (!far) want.push_back({q, p.i, p.j});
        const bool open = far && q % 3 == 0;
        opened += open;
        EXPECT_EQ(pact[q], open || q % 3 != 0 ? 0 : kInContact) << "pair " << q;
      }
      EXPECT_EQ(staged, want);
      // Both outcomes, openings and several flushes occur: the case tests something.
      EXPECT_GT(want.size(), 200u);
      EXPECT_LT(want.size(), cand.size() - 200);
      EXPECT_GT(opened, 50);
      EXPECT_GT(calls, 5);
    }
  }
}
