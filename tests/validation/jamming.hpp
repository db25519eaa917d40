#pragma once
// Frictionless jamming of spherocylinders by quasi-static compression with the FIRE minimiser,
// and the isostatic count of Heussinger, PRE 102, 022903 (2020): z_c = 8 + 2 f0 (docs/validation.md).
//
// Protocol: random rods at phi_start in a fully periodic cube, overlaps minimised away; then
// repeatedly rescale the box and the centres affinely to a higher phi and minimise. A minimised
// state is jammed when its residual elastic energy per rod exceeds e_jam. After the first jammed
// trial the step is halved and the compression restarts from the last unjammed state (bisection),
// until the bracket [phi_lo, phi_hi] is narrower than dphi_min. Then, for the contact network,
// the last unjammed state is compressed in steps of dphi_min / 2 until it jams (phi_hi is updated).
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <iostream>
#include <memory>
#include <vector>

#include "engine/simulation.hpp"
#include "protocol/generate.hpp"
#include "protocol/prepare.hpp"

namespace rodpile::validation {

struct JamParams {
  double length = 5.0;  ///< backbone length l [d]
  int n = 320;          ///< rods
  std::uint64_t seed = 1;
  double phi_start = 0.3;
  double dphi0 = 0.02;             ///< first compression step
  double dphi_min = 5e-4;          ///< stop when phi_hi - phi_lo < dphi_min
  double e_jam = 1e-10;            ///< jammed when E/N > e_jam after minimisation [k_n d^2]
  double force_tol = 1e-9;         ///< FIRE stops when every |F|, |tau| < force_tol
  std::int64_t max_steps = 30000;  ///< per minimisation; a state still above e_jam then counts as jammed
  double overlap_min = 1e-7;       ///< a contact bears load when its overlap exceeds this [d]
  bool verbose = false;
};

struct JamResult {
  double phi_lo = 0, phi_hi = 0;  ///< last unjammed and first jammed packing fraction
  double e_per_rod = 0;           ///< residual energy per rod at phi_hi [k_n d^2]
  int n_rattlers = 0;             ///< rods removed by the stability criterion
  int n_backbone = 0;             ///< rods left
  double z = 0;                   ///< mean contact number of the rods left
  double z_all = 0;               ///< 2 N_c / N over all rods, no rattler removal
  double f0 = 0;                  ///< fraction of the rods left with end contacts at both ends
  std::int64_t fire_steps = 0;    ///< total FIRE iterations
  int trials = 0;                 ///< minimisations
};

/// Contact statistics of a minimised state. A contact counts when its overlap exceeds
/// overlap_min. Rattlers are removed recursively: a rod needs at least dof + 1 load-bearing
/// contacts, dof = 4 (two translations and two rotations normal to the axis; the axial translation
/// is a zero mode) plus 1 when both of its ends are touched (the axial translation is then blocked).
inline void contact_statistics(const Simulation& sim, double overlap_min, JamResult& out) {
  const State& st = sim.state();
  const std::size_t n = st.size();
  struct C {
    std::int64_t i, j;
    int end_i, end_j;  // -1: s = -l/2, +1: s = +l/2, 0: side
  };
  std::vector<C> cs;
  for (const ContactRecord& r : sim.contacts()) {
    if (r.id_j < 0 || r.overlap <= overlap_min) continue;
    cs.push_back(C{r.id_i, r.id_j, r.end_i ? (r.s_i < 0 ? -1 : 1) : 0, r.end_j ? (r.s_j < 0 ? -1 : 1) : 0});
  }
  out.z_all = 2.0 * static_cast<double>(cs.size()) / static_cast<double>(n);
  std::vector<char> alive(n, 1);
  std::vector<int> deg(n);
  std::vector<char> lo(n), hi(n);
  for (bool changed = true; changed;) {
    std::fill(deg.begin(), deg.end(), 0);
    std::fill(lo.begin(), lo.end(), 0);
    std::fill(hi.begin(), hi.end(), 0);
    for (const C& c : cs) {
      if (!alive[c.i] || !alive[c.j]) continue;
      ++deg[c.i];
      ++deg[c.j];
      if (c.end_i < 0) lo[c.i] = 1;
      if (c.end_i > 0) hi[c.i] = 1;
      if (c.end_j < 0) lo[c.j] = 1;
      if (c.end_j > 0) hi[c.j] = 1;
    }
    changed = false;
    for (std::size_t i = 0; i < n; ++i) {
      const int need = 5 + ((lo[i] && hi[i]) ? 1 : 0);
      if (alive[i] && deg[i] < need) {
        alive[i] = 0;
        changed = true;
      }
    }
  }
  int left = 0, both = 0;
  long dsum = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!alive[i]) continue;
    ++left;
    dsum += deg[i];
    if (lo[i] && hi[i]) ++both;
  }
  out.n_backbone = left;
  out.n_rattlers = static_cast<int>(n) - left;
  out.z = left > 0 ? static_cast<double>(dsum) / left : 0.0;
  out.f0 = left > 0 ? static_cast<double>(both) / left : 0.0;
}

/// Affine rescaling of a periodic state to packing fraction phi (protocol/prepare.hpp).
inline State rescaled(const State& ref, double phi) {
  State st = ref;
  rescale_to_phi(st, phi);
  return st;
}

inline JamResult find_jamming(const JamParams& p) {
  const RodShape shape = RodShape::uniform(1.0, p.length, 1.0);
  const double L0 = std::cbrt(p.n * shape.volume() / p.phi_start);
  ForceField ff;
  ff.pair = ContactParams{1.0, 0.0, 0.0, 0.0, 0.0, 0.0, true};  // frictionless, undamped
  EngineOptions opt;
  opt.threads = 1;
  opt.skin = 0.3;
  MinimizeParams mp;
  mp.max_overlap = 0.0;  // stop on forces (or no contact at all): a jammed state keeps its overlaps
  mp.force_tol = p.force_tol;
  mp.max_steps = p.max_steps;

  JamResult res;
  // Minimise a copy of s0; returns the simulation (its state and contacts) and E/N.
  auto relax = [&](const State& s0, double& e_per_rod) {
    auto sim = std::make_unique<Simulation>(s0, ff, opt);
    const MinimizeResult r = sim->minimize(mp);
    sim->recompute_forces();
    res.fire_steps += r.steps;
    ++res.trials;
    e_per_rod = r.energy / p.n;
    if (p.verbose)
      std::printf("[jam] phi %.5f  E/N %.3e  steps %lld  converged %d  max F %.2e\n",
                  p.n * shape.volume() / s0.box.volume(), e_per_rod, static_cast<long long>(r.steps),
                  r.converged ? 1 : 0, r.max_force);
    return sim;
  };

  double e = 0;
  State ref = relax(random_rods(p.n, L0, L0, L0, shape, p.seed), e)->state();
  double phi_lo = p.phi_start, dphi = p.dphi0, phi_hi = 1.0;
  std::unique_ptr<Simulation> jammed;
  while (phi_hi - phi_lo > p.dphi_min) {
    const double trial = std::min(phi_lo + dphi, 0.5 * (phi_lo + phi_hi));
    auto sim = relax(rescaled(ref, trial), e);
    if (e > p.e_jam) {
      if (p.verbose) {
        JamResult tmp;
        contact_statistics(*sim, p.overlap_min, tmp);
        std::printf("[jam]   jammed: z %.4f  f0 %.4f  8+2f0 %.4f  rattlers %d\n", tmp.z, tmp.f0,
                    8 + 2 * tmp.f0, tmp.n_rattlers);
      }
      phi_hi = trial;
      jammed = std::move(sim);
      res.e_per_rod = e;
      dphi *= 0.5;
    } else {
      phi_lo = trial;
      ref = sim->state();
    }
  }
  // The bracket's jammed state may come from a long compression step; for the contact network
  // approach jamming from the last unjammed state in steps of dphi_min / 2, minimising each to the
  // full step budget.
  mp.max_steps = 4 * p.max_steps;
  for (int k = 0; k < 40; ++k) {
    const double trial = phi_lo + 0.5 * p.dphi_min;
    auto sim = relax(rescaled(ref, trial), e);
    if (e > p.e_jam) {
      phi_hi = trial;
      jammed = std::move(sim);
      res.e_per_rod = e;
      break;
    }
    phi_lo = trial;
    ref = sim->state();
  }
  res.phi_lo = phi_lo;
  res.phi_hi = phi_hi;
  if (jammed) contact_statistics(*jammed, p.overlap_min, res);
  return res;
}

/// find_jamming, with its result, counts and wall time printed on one "[jamming]" line.
inline JamResult find_jamming_and_report(const JamParams& p) {
  const auto t0 = std::chrono::steady_clock::now();
  const JamResult r = find_jamming(p);
  const double sec = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "[jamming] l = " << p.length << ", N = " << p.n << ", seed " << p.seed << ": phi_J in ["
            << r.phi_lo << ", " << r.phi_hi << "], E/N = " << r.e_per_rod << ", rattlers " << r.n_rattlers
            << ", z = " << r.z << " (all rods " << r.z_all << "), f0 = " << r.f0
            << ", 8 + 2 f0 = " << 8 + 2 * r.f0 << ", z - (8 + 2 f0) = " << r.z - 8 - 2 * r.f0 << " | "
            << r.trials << " minimisations, " << r.fire_steps << " FIRE steps, " << sec << " s\n";
  return r;
}

}  // namespace rodpile::validation
