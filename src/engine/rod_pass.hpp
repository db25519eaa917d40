#pragma once
// The rod pass of a step: each rod's opening kick and drift (with the exact free rotation), its
// wrap into the box, its record for the pair loop (RodKin) and the displacement of its backbone
// since the neighbour list's build. rod_record is the scalar reference, one rod; rod_pass does
// the same for a range of rods four at a time, with the bits of rod_record for every rod
// (tests/test_rod_pass.cpp). Rods that need libm's sin/cos (a rotation half-angle beyond
// kSmallHalfAngle, or NaN) or a wrap take rod_record itself.
#include <cmath>
#include <cstddef>

#include "core/state.hpp"
#include "engine/pair_batch.hpp"
#include "engine/pair_eval.hpp"
#include "neighbor/neighbor_list.hpp"
#include "physics/rigid_body.hpp"

namespace rodpile::rodpass {

/// One velocity-Verlet step's constants: dt and dt/2 [tau], 1/m [1/m], 1/I_perp [1/(m d^2)] and
/// the spin rate 1/I_par - 1/I_perp of the free rotation (0 for a sphere).
struct Drift {
  double dt, hdt, inv_m, inv_iperp, spin_rate;
};

/// Wrap rod i into the box on periodic axes (image counters follow).
inline void wrap_rod(State& st, std::size_t i) {
  const Box& b = st.box;
  for (int k = 0; k < 3; ++k) {
    if (!b.periodic[k]) continue;
    const double lo = b.lo[k], L = b.length(k);
    double& x = st.pos[i][k];
    if (x >= lo && x < lo + L) continue;
    const double shift = std::floor((x - lo) / L);
    x -= shift * L;
    if (x >= lo + L) x -= L;  // guard against rounding at the upper edge
    if (x < lo) x = lo;
    st.image[i][k] += static_cast<int>(shift);
  }
}

/// What the pass reads and writes, all in the engine's internal order.
struct RodPassArrays {
  State* in = nullptr;          ///< positions, orientations, velocities, momenta, images (updated)
  const Vec3* f = nullptr;      ///< forces of the last evaluation [k_n d] (read with a drift)
  const Vec3* t = nullptr;      ///< torques [k_n d^2]
  const Vec3* ref_x = nullptr;  ///< centres at the list's build [d]
  const Vec3* ref_u = nullptr;  ///< axes at the list's build
  pair::RodKin* kin = nullptr;  ///< out: the rods' records (32-byte aligned)
  double* disp = nullptr;       ///< out: backbone_displacement since the build [d]
};

/// Rod k: with a drift, the opening kick, the drift and the wrap; then its record and its
/// backbone displacement (minimum image mi, half-length h).
RODPILE_ALWAYS_INLINE void rod_record(const RodPassArrays& a, std::size_t k, const Drift* g,
                                      const pair::MinImage& mi, double h) {
  State& in = *a.in;
  if (g != nullptr) {
    in.vel[k] += (g->hdt * g->inv_m) * a.f[k];
    in.angmom[k] += g->hdt * a.t[k];
    in.pos[k] += g->dt * in.vel[k];
    in.quat[k] = free_rotation(in.quat[k], in.angmom[k], g->inv_iperp, g->spin_rate, g->dt);
    wrap_rod(in, k);
  }
  a.kin[k] = pair::rod_kin(in, k);
  a.disp[k] = backbone_displacement(mi(a.kin[k].x - a.ref_x[k]), a.kin[k].u - a.ref_u[k], h);
}

/// Rods [k0, k1) as rod_record, four at a time. Returns whether some rod's displacement is not
/// <= limit (NaN counts as moved), the list's rebuild test. isa must be available.
bool rod_pass(const RodPassArrays& a, std::size_t k0, std::size_t k1, const Drift* g,
              const pair::MinImage& mi, double h, double limit, pair::BatchIsa isa = pair::batch_isa());

}  // namespace rodpile::rodpass
