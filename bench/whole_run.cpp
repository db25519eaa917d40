// Whole-run benchmark driver behind bench/run_bench.sh (not a Google Benchmark binary).
//
//   rodpile_bench packing --l L --n N --phi PHI [--aspect A] [--seed S] [--fire-steps M]
//                         [--vrms V] --out FILE
//       random rods in an lx x lx x (A lx) periodic box, frictionless FIRE (at most M steps),
//       then Gaussian velocities (rms V per component, tip speed of the same size for the
//       rotation), written as a dump (src/io/dump.hpp).
//   rodpile_bench tile --in FILE (--k K | --kx X --ky Y --kz Z) [--seed S] [--vrms V] [--shuffle 1] --out
//   FILE
//     (--shuffle 1 stores the copies' rods in random order, as generated rods are: the engine must
//      not depend on the storage order for its speed)
//       the periodic packing repeated K x K x K (or X x Y x Z) times (same density and local
//       structure), with fresh velocities: N = 18432 and the N = 1e3 ... 1e6 scaling series.
//   rodpile_bench run --in FILE --steps S [--threads T] [--warmup W] [--label TEXT] [--pile 1] [--dt DT]
//       W untimed steps, then S timed steps of Simulation::run with the paper's contact law
//       (no gravity, no floor: fully periodic); prints one "RESULT key=value ..." line.
//       --pile 1: the settle stage's forces instead (z open, the paper's floor under the lowest
//       rod, gravity 1e-3 d/tau^2, mu = 0.1), for a pile such as a settle or collapse dump.
//       --dt: the time step [tau] (default 0.01).
//   rodpile_bench lammps-data --in FILE --style sphere|body|multisphere --out FILE
//       the same state as a LAMMPS data file for bench/lammps/in.*.
#include <omp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iostream>
#include <map>
#include <numbers>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>

#include "engine/pair_batch.hpp"
#include "engine/simulation.hpp"
#include "engine/stage_timers.hpp"
#include "io/dump.hpp"
#include "protocol/generate.hpp"

using namespace rodpile;

namespace {

using Args = std::map<std::string, std::string>;

Args parse(int argc, char** argv, int first) {
  Args a;
  for (int i = first; i < argc; ++i) {
    std::string k = argv[i];
    if (k.rfind("--", 0) != 0 || i + 1 >= argc) throw std::invalid_argument("bad argument: " + k);
    a[k.substr(2)] = argv[++i];
  }
  return a;
}

std::string need(const Args& a, const std::string& k) {
  auto it = a.find(k);
  if (it == a.end()) throw std::invalid_argument("missing --" + k);
  return it->second;
}
double num(const Args& a, const std::string& k, double def) {
  auto it = a.find(k);
  return it == a.end() ? def : std::stod(it->second);
}

/// Resident set size of this process [bytes] (Linux /proc), 0 if unknown.
double rss_bytes() {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind("VmRSS:", 0) == 0) return 1024.0 * std::stod(line.substr(6));
  return 0;
}

/// Gaussian translational velocities (rms v per component) and rotations about axes normal to
/// the rod whose tip speed has the same rms; deterministic for a seed.
void set_velocities(State& st, double v, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  const double wr = v / (st.shape.half_length() + st.shape.radius());
  for (std::size_t i = 0; i < st.size(); ++i) {
    st.vel[i] = {v * g(rng), v * g(rng), v * g(rng)};
    const Vec3 u = st.axis(i);
    Vec3 w{wr * g(rng), wr * g(rng), wr * g(rng)};
    w -= dot(w, u) * u;
    st.angmom[i] = st.angmom_from_omega(i, w);
  }
}

int cmd_packing(const Args& a) {
  const double l = num(a, "l", 10), phi = num(a, "phi", 0.42), aspect = num(a, "aspect", 3);
  const auto n = static_cast<std::int64_t>(num(a, "n", 6144));
  const auto seed = static_cast<std::uint64_t>(num(a, "seed", 1));
  const RodShape shape = RodShape::uniform(1.0, l, 1.0);
  const double lx = std::cbrt(static_cast<double>(n) * shape.volume() / (phi * aspect));
  State st = random_rods(n, lx, lx, aspect * lx, shape, seed);
  const auto t0 = std::chrono::steady_clock::now();
  Simulation sim(st, ForceField{}, EngineOptions{});
  MinimizeParams mp;
  mp.max_steps = static_cast<std::int64_t>(num(a, "fire-steps", 5000));
  const MinimizeResult r = sim.minimize(mp);
  st = sim.state();
  set_velocities(st, num(a, "vrms", 0.05), seed + 1000);
  st.step = 0;
  st.time = 0;
  io::write_dump(need(a, "out"), st);
  std::printf(
      "packing l=%g N=%lld phi=%g box=%.3f x %.3f x %.3f fire_steps=%lld converged=%d max_overlap=%.3g "
      "seconds=%.1f\n",
      l, static_cast<long long>(n), phi, lx, lx, aspect * lx, static_cast<long long>(r.steps),
      r.converged ? 1 : 0, r.max_overlap,
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return 0;
}

int cmd_tile(const Args& a) {
  const State in = io::read_dump(need(a, "in"));
  const int k = static_cast<int>(num(a, "k", 1));
  const int kk[3] = {static_cast<int>(num(a, "kx", k)), static_cast<int>(num(a, "ky", k)),
                     static_cast<int>(num(a, "kz", k))};
  State st;
  st.shape = in.shape;
  st.box = in.box;
  Vec3 L{in.box.length(0), in.box.length(1), in.box.length(2)};
  for (int d = 0; d < 3; ++d) st.box.hi[d] = in.box.lo[d] + kk[d] * L[d];
  struct Copy {
    Vec3 x;
    Quat q;
  };
  std::vector<Copy> rods;
  for (int ix = 0; ix < kk[0]; ++ix)
    for (int iy = 0; iy < kk[1]; ++iy)
      for (int iz = 0; iz < kk[2]; ++iz)
        for (std::size_t i = 0; i < in.size(); ++i)
          rods.push_back({in.pos[i] + Vec3{ix * L.x, iy * L.y, iz * L.z}, in.quat[i]});
  const auto seed = static_cast<std::uint64_t>(num(a, "seed", 7));
  if (num(a, "shuffle", 0) != 0) {
    std::mt19937_64 rng(seed + 17);
    std::shuffle(rods.begin(), rods.end(), rng);
  }
  std::int64_t id = 0;
  for (const Copy& c : rods) st.add_rod(id++, c.x, c.q);
  set_velocities(st, num(a, "vrms", 0.05), seed);
  io::write_dump(need(a, "out"), st);
  std::printf("tile %d x %d x %d N=%zu\n", kk[0], kk[1], kk[2], st.size());
  return 0;
}

int cmd_run(const Args& a) {
  const double rss0 = rss_bytes();
  const State st = io::read_dump(need(a, "in"));
  EngineOptions opt;
  opt.threads = static_cast<int>(num(a, "threads", 1));
  opt.skin = num(a, "skin", opt.skin);
  opt.dt = num(a, "dt", opt.dt);
  opt.max_overlap = 0.95;  // the packings keep some FIRE residue (see docs/performance.md)
  const auto steps = static_cast<std::int64_t>(num(a, "steps", 100));
  const auto warm = static_cast<std::int64_t>(num(a, "warmup", 5));
  ForceField ff;
  State st0 = st;
  if (num(a, "pile", 0) != 0) {  // as the settle stage (protocol/runner.cpp) sets it up
    st0.box.periodic[2] = false;
    for (auto& im : st0.image) im[2] = 0;
    ff.floor_enabled = true;
    ff.floor_z = lowest_surface_z(st0);
    ff.gravity = {0, 0, -1e-3};
    opt.max_overlap = 0.99;
  }
  Simulation sim(st0, ff, opt);
  sim.run(warm);
  const double c0 = static_cast<double>(sim.thermo().contacts);
  const std::int64_t b0 = sim.neighbors().stats().builds;
  const std::int64_t g0 = sim.neighbors().stats().grid_builds;
  const std::int64_t pb0 = sim.neighbors().stats().partial_builds;
  const std::int64_t d0 = sim.neighbors().stats().deferred;
  perf::reset_stage_times();
  perf::enable_stage_timers(true);
  // CPU time of the whole process next to the wall time: on a machine shared with other jobs the
  // wall rate swings with the load, the 1-thread CPU rate much less (it excludes descheduled time).
  auto cpu_now = [] {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  };
  const double cpu0 = cpu_now();
  const auto t0 = std::chrono::steady_clock::now();
  sim.run(steps);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const double cpu = cpu_now() - cpu0;
  perf::enable_stage_timers(false);
  const double rss1 = rss_bytes();
  const Thermo th = sim.thermo();
  const double contacts = 0.5 * (c0 + static_cast<double>(th.contacts));
  const NeighborStats& ns = sim.neighbors().stats();
  const double n = static_cast<double>(st.size());
  // FNV-1a over the bits of the final positions and angular momenta: equal checksums mean a
  // bitwise identical trajectory (used to check that an optimisation changes no result).
  std::uint64_t hash = 1469598103934665603ull;
  auto mix = [&hash](const Vec3& v) {
    for (double x : {v.x, v.y, v.z}) {
      std::uint64_t b;
      std::memcpy(&b, &x, sizeof b);
      hash = (hash ^ b) * 1099511628211ull;
    }
  };
  for (std::size_t i = 0; i < st.size(); ++i) {
    mix(sim.state().pos[i]);
    mix(sim.state().angmom[i]);
  }
  std::printf(
      "RESULT label=%s l=%g N=%zu threads=%d steps=%lld wall_s=%.4f cpu_s=%.4f rod_steps_per_s=%.4g "
      "rod_steps_per_cpu_s=%.4g contacts_per_s=%.4g "
      "contacts_per_rod=%.3f pairs_per_rod=%.2f candidates_per_rod=%.2f builds=%lld grid_builds=%lld "
      "partial_builds=%lld deferred=%lld bytes_per_rod=%.0f "
      "max_overlap=%.3g checksum=%016llx isa=%s",
      a.count("label") ? a.at("label").c_str() : "-", st.shape.length, st.size(), omp_get_max_threads(),
      static_cast<long long>(steps), wall, cpu, n * static_cast<double>(steps) / wall,
      n * static_cast<double>(steps) / cpu, contacts * static_cast<double>(steps) / wall, 2.0 * contacts / n,
      ns.pairs_per_rod, ns.candidates_per_rod, static_cast<long long>(ns.builds - b0),
      static_cast<long long>(ns.grid_builds - g0), static_cast<long long>(ns.partial_builds - pb0),
      static_cast<long long>(ns.deferred - d0), (rss1 - rss0) / n, th.max_overlap,
      static_cast<unsigned long long>(hash), pair::batch_isa_name(pair::batch_isa()));
  const perf::StageTimes& t = perf::stage_times();
  for (int s = 0; s < perf::kNumStages; ++s)
    std::printf(" t_%s=%.1f%%", perf::stage_name(s), 100.0 * t.seconds[s] / wall);
  std::printf("\n");
  return 0;
}

int cmd_lammps_data(const Args& a) {
  const State st = io::read_dump(need(a, "in"));
  const std::string style = need(a, "style");
  std::ofstream f(need(a, "out"));
  f.precision(17);
  const RodShape& s = st.shape;
  const double h = s.half_length(), d = s.diameter, pi = std::numbers::pi;
  // Multisphere: spheres of diameter d every d/2 along the backbone, end spheres at the caps.
  const int per =
      style == "multisphere" ? std::max(1, static_cast<int>(std::lround(s.length / (0.5 * d))) + 1) : 1;
  const std::size_t natoms = st.size() * static_cast<std::size_t>(per);
  f << "rodpile packing, l = " << s.length << ", style " << style << "\n\n";
  f << natoms << " atoms\n";
  if (style == "body") f << st.size() << " bodies\n";
  f << "1 atom types\n\n";
  const char* ax[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k)
    f << st.box.lo[k] << " " << st.box.hi[k] << " " << ax[k] << "lo " << ax[k] << "hi\n";
  f << "\nAtoms\n\n";
  const double dens = s.mass / per / (pi * d * d * d / 6.0);  // sub-sphere density for mass m / per
  std::ostringstream vel, mol;
  vel.precision(17);
  for (std::size_t i = 0; i < st.size(); ++i) {
    const Vec3 u = st.axis(i), w = st.omega(i);
    if (style == "sphere") {
      f << i + 1 << " 1 " << d << " " << dens << " " << st.pos[i].x << " " << st.pos[i].y << " "
        << st.pos[i].z << "\n";
      vel << i + 1 << " " << st.vel[i].x << " " << st.vel[i].y << " " << st.vel[i].z << " " << w.x << " "
          << w.y << " " << w.z << "\n";
    } else if (style == "body") {
      f << i + 1 << " 1 1 " << s.mass << " " << st.pos[i].x << " " << st.pos[i].y << " " << st.pos[i].z
        << "\n";
      const Vec3 L = st.angmom[i];
      vel << i + 1 << " " << st.vel[i].x << " " << st.vel[i].y << " " << st.vel[i].z << " " << L.x << " "
          << L.y << " " << L.z << "\n";
    } else if (style == "multisphere") {
      for (int m = 0; m < per; ++m) {
        const double off = per > 1 ? -h + 2.0 * h * m / (per - 1) : 0.0;
        const Vec3 p = st.pos[i] + off * u;
        const Vec3 v = st.vel[i] + cross(w, off * u);
        const std::size_t id = i * per + m + 1;
        f << id << " 1 " << d << " " << dens << " " << p.x << " " << p.y << " " << p.z << "\n";
        vel << id << " " << v.x << " " << v.y << " " << v.z << " " << w.x << " " << w.y << " " << w.z << "\n";
        mol << id << " " << i + 1 << "\n";
      }
    } else {
      throw std::invalid_argument("unknown --style " + style);
    }
  }
  f << "\nVelocities\n\n" << vel.str();
  if (style == "multisphere") f << "\nMolecules\n\n" << mol.str();
  if (style == "body") {
    // 2-vertex rounded polyhedron: integers N E F, then 13 doubles: the space-frame inertia
    // tensor (xx yy zz xy xz yz; LAMMPS takes the orientation from its principal axes), the two
    // vertices relative to the centre and the rounding diameter.
    f << "\nBodies\n\n";
    for (std::size_t i = 0; i < st.size(); ++i) {
      const Vec3 u = st.axis(i);
      const double ip = s.inertia_perp, ia = s.inertia_axial;
      auto I = [&](int p, int q) { return ip * (p == q ? 1.0 : 0.0) + (ia - ip) * u[p] * u[q]; };
      f << i + 1 << " 3 13\n2 1 0\n"
        << I(0, 0) << " " << I(1, 1) << " " << I(2, 2) << " " << I(0, 1) << " " << I(0, 2) << " " << I(1, 2)
        << "\n"
        << -h * u.x << " " << -h * u.y << " " << -h * u.z << "\n"
        << h * u.x << " " << h * u.y << " " << h * u.z << "\n"
        << d << "\n";
    }
  }
  std::printf("lammps-data style=%s atoms=%zu spheres_per_rod=%d\n", style.c_str(), natoms, per);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::cerr
        << "usage: rodpile_bench packing|tile|run|lammps-data --key value ... (see bench/whole_run.cpp)\n";
    return 2;
  }
  try {
    const std::string cmd = argv[1];
    const Args a = parse(argc, argv, 2);
    if (cmd == "packing") return cmd_packing(a);
    if (cmd == "tile") return cmd_tile(a);
    if (cmd == "run") return cmd_run(a);
    if (cmd == "lammps-data") return cmd_lammps_data(a);
    std::cerr << "unknown command " << cmd << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "rodpile_bench: " << e.what() << "\n";
    return 1;
  }
}
