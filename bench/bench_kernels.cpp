// Google Benchmark kernels of the engine's hot paths: backbone-backbone closest points, the
// contact law, one contact scalar versus four-lane batched, the neighbour-list build and the whole force loop
// (Simulation::run) on a minimised packing for l = 0, 10, 40.
//   build-perf/bench_kernels --benchmark_filter=Run
#include <benchmark/benchmark.h>

#include <map>
#include <memory>
#include <random>

#include "engine/pair_batch.hpp"
#include "engine/simulation.hpp"
#include "geometry/segment_distance.hpp"
#include "neighbor/neighbor_list.hpp"
#include "physics/contact_law.hpp"
#include "protocol/generate.hpp"

using namespace rodpile;

namespace {

Vec3 random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  Vec3 u{g(rng), g(rng), g(rng)};
  return u / norm(u);
}

/// Random segment pairs whose centres are within (l + d) of each other: the kind of pairs a
/// Verlet list hands to the force loop.
struct SegmentPairs {
  std::vector<Vec3> c1, u1, c2, u2;
  explicit SegmentPairs(double l, int n = 4096) {
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> U(-1, 1);
    for (int k = 0; k < n; ++k) {
      c1.push_back({0, 0, 0});
      u1.push_back(random_unit(rng));
      c2.push_back(0.5 * (l + 1.0) * Vec3{U(rng), U(rng), U(rng)});
      u2.push_back(random_unit(rng));
    }
  }
};

void BM_SegmentDistance(benchmark::State& state) {
  const double l = static_cast<double>(state.range(0));
  const SegmentPairs p(l);
  const std::size_t n = p.c1.size();
  std::size_t k = 0;
  for (auto _ : state) {
    const SegmentClosest s = closest_points(p.c1[k], p.u1[k], 0.5 * l, p.c2[k], p.u2[k], 0.5 * l);
    benchmark::DoNotOptimize(s);
    k = k + 1 == n ? 0 : k + 1;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_SegmentDistance)->Arg(0)->Arg(10)->Arg(40);

void BM_SegmentDistanceParallel(benchmark::State& state) {
  const Vec3 c1{0, 0, 0}, u1{1, 0, 0}, c2{0.3, 0.8, 0}, u2{-1, 1e-8, 0};
  for (auto _ : state) {
    const SegmentClosest s = closest_points(c1, u1, 5.0, c2, u2, 5.0);
    benchmark::DoNotOptimize(s);
  }
}
BENCHMARK(BM_SegmentDistanceParallel);

void BM_ContactLaw(benchmark::State& state) {
  const ContactParams p;
  std::mt19937_64 rng(3);
  std::vector<Vec3> n, v, xi;
  for (int k = 0; k < 1024; ++k) {
    n.push_back(random_unit(rng));
    v.push_back(0.05 * random_unit(rng));
    xi.push_back(0.01 * random_unit(rng));
  }
  std::size_t k = 0;
  for (auto _ : state) {
    const ContactForce f = contact_force(p, n[k], 0.01, v[k], xi[k], 0.01);
    benchmark::DoNotOptimize(f);
    k = (k + 1) & 1023;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_ContactLaw);

/// Random pairs in contact (centres within reach, rods that touch), with motion and springs: the
/// pairs the force loop hands to the law, for the scalar-versus-batch kernels below.
struct ContactPairs {
  std::vector<pair::RodKin> a, b;
  std::vector<Vec3> xi;
  ContactPairs(double l, int n = 4096) {
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> U(-1, 1);
    const double h = 0.5 * l;
    while (static_cast<int>(a.size()) < n) {
      pair::RodKin ra, rb;
      ra.u = random_unit(rng);
      rb.u = random_unit(rng);
      rb.x = 0.5 * (l + 1.0) * Vec3{U(rng), U(rng), U(rng)};
      ra.v = 0.05 * random_unit(rng);
      rb.v = 0.05 * random_unit(rng);
      ra.w = 0.01 * random_unit(rng);
      rb.w = 0.01 * random_unit(rng);
      const SegmentClosest sc = closest_points(ra.x, ra.u, h, rb.x, rb.u, h);
      if (sc.dist2 >= 1.0) continue;
      a.push_back(ra);
      b.push_back(rb);
      xi.push_back(0.01 * random_unit(rng));
    }
  }
};

/// One contact per item through the scalar reference pair::eval_pair.
void BM_PairScalar(benchmark::State& state) {
  const double l = static_cast<double>(state.range(0));
  ContactPairs c(l);
  const ContactParams p;
  const std::size_t n = c.a.size();
  std::size_t k = 0;
  for (auto _ : state) {
    const pair::PairEval e =
        pair::eval_pair(c.a[k], c.b[k], c.a[k].x - c.b[k].x, 0.5 * l, 1.0, p, c.xi[k], 0.0);
    benchmark::DoNotOptimize(e);
    k = k + 1 == n ? 0 : k + 1;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_PairScalar)->Arg(0)->Arg(10)->Arg(40);

/// The same contacts through the four-lane kernel, 64 per batch (staging, record loads and the
/// stores into the pair records and gather entries included); second argument 0 = baseline
/// (SSE2), 1 = AVX2, 2 = AVX-512.
void BM_PairBatch(benchmark::State& state) {
  const double l = static_cast<double>(state.range(0));
  const pair::BatchIsa isa = state.range(1) == 2   ? pair::BatchIsa::kAvx512
                             : state.range(1) == 1 ? pair::BatchIsa::kAvx2
                                                   : pair::BatchIsa::kBaseline;
  if (!pair::batch_isa_available(isa)) {
    state.SkipWithError("instruction set not available on this CPU");
    return;
  }
  ContactPairs c(l);
  const ContactParams p;
  const int n = static_cast<int>(c.a.size());
  // Pair k of rods 2k, 2k + 1 with gather entries 2k, 2k + 1; dt = 0, so the springs stay.
  std::vector<pair::RodKin> kin;
  std::vector<pair::PairData> pdat;
  std::vector<std::uint8_t> pact(static_cast<std::size_t>(n), pair::kInContact);
  std::vector<pair::PairIdx> epos;
  for (int k = 0; k < n; ++k) {
    kin.push_back(c.a[k]);
    kin.push_back(c.b[k]);
    pdat.push_back({c.xi[k], 0.0});
    epos.push_back({2 * k, 2 * k + 1});
  }
  std::vector<pair::GatherEntry> gout(2 * static_cast<std::size_t>(n));
  std::vector<double> pslip(static_cast<std::size_t>(n), 0.0);
  const pair::PairArrays arrays{kin.data(), pdat.data(), pact.data(), epos.data(), gout.data(), pslip.data()};
  Box open;
  open.periodic = {false, false, false};
  const pair::MinImage mi(open);
  pair::PairBatch batch;
  int k = 0;
  for (auto _ : state) {
    for (int j = 0; j < pair::PairBatch::kCap; ++j, k = k + 1 == n ? 0 : k + 1)
      batch.push(k, 2 * k, 2 * k + 1);
    pair::eval_pair_batch(batch, arrays, mi, p, 0.5 * l, 1.0, 0.0, isa);
    benchmark::DoNotOptimize(gout[0].f.x);
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * pair::PairBatch::kCap);
}
BENCHMARK(BM_PairBatch)
    ->Args({0, 0})
    ->Args({0, 1})
    ->Args({0, 2})
    ->Args({10, 0})
    ->Args({10, 1})
    ->Args({10, 2})
    ->Args({40, 0})
    ->Args({40, 1})
    ->Args({40, 2});

/// Minimised periodic packings, made once per (l, N) and shared by the benchmarks below.
const State& packing(double l, int n) {
  static std::map<std::pair<double, int>, State> cache;
  auto it = cache.find({l, n});
  if (it != cache.end()) return it->second;
  const double phi = l == 0 ? 0.55 : (l <= 10 ? 0.42 : (l <= 20 ? 0.23 : 0.1));
  const RodShape shape = RodShape::uniform(1.0, l, 1.0);
  const double lx = std::cbrt(n * shape.volume() / phi);  // cubic box
  State st = random_rods(n, lx, lx, lx, shape, 11);
  Simulation sim(st, ForceField{}, EngineOptions{});
  MinimizeParams mp;
  mp.max_steps = 300;  // a representative dense state, not a converged one
  sim.minimize(mp);
  st = sim.state();
  std::mt19937_64 rng(2);
  std::normal_distribution<double> g(0, 0.05);
  for (auto& v : st.vel) v = {g(rng), g(rng), g(rng)};
  return cache.emplace(std::make_pair(l, n), st).first->second;
}

int n_for(double l) { return l == 0 ? 8000 : (l <= 10 ? 4000 : 3000); }

void BM_NeighborBuild(benchmark::State& state) {
  const double l = static_cast<double>(state.range(0));
  const State& st = packing(l, n_for(l));
  NeighborList nl(0.4);
  for (auto _ : state) {
    nl.build(st);
    benchmark::DoNotOptimize(nl.pairs().data());
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(st.size()));
  state.counters["candidates_per_rod"] = nl.stats().candidates_per_rod;
  state.counters["pairs_per_rod"] = nl.stats().pairs_per_rod;
}
BENCHMARK(BM_NeighborBuild)->Arg(0)->Arg(10)->Arg(40)->Unit(benchmark::kMillisecond);

/// Simulation::run: items = rod-steps. Args: l, threads.
void BM_Run(benchmark::State& state) {
  const double l = static_cast<double>(state.range(0));
  const State& st = packing(l, n_for(l));
  EngineOptions opt;
  opt.threads = static_cast<int>(state.range(1));
  opt.max_overlap = 0.95;  // the short FIRE leaves overlaps up to ~0.7 d for l = 40
  Simulation sim(st, ForceField{}, opt);
  constexpr int kSteps = 20;
  for (auto _ : state) sim.run(kSteps);
  state.SetItemsProcessed(state.iterations() * kSteps * static_cast<std::int64_t>(st.size()));
  state.counters["contacts_per_rod"] = 2.0 * static_cast<double>(sim.thermo().contacts) / st.size();
}
BENCHMARK(BM_Run)
    ->Args({0, 1})
    ->Args({10, 1})
    ->Args({40, 1})
    ->Args({0, 2})
    ->Args({10, 2})
    ->Args({40, 2})
    ->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
