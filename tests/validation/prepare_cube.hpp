#pragma once
// Shared by tests/test_prepare.cpp and the prepare validations: an independent brute-force gap,
// bitwise state comparison, and the runner's compress protocol on library calls in a cube.
#include <algorithm>
#include <cmath>
#include <cstring>

#include "geometry/segment_distance.hpp"
#include "protocol/generate.hpp"
#include "protocol/prepare.hpp"

namespace rodpile::testing {

/// Independent O(N^2) reference: min over pairs of backbone distance - d, minimum image by an
/// explicit search over the 27 periodic images (no Box::minimum_image).
inline double brute_smallest_gap(const State& st) {
  const double h = st.shape.half_length();
  double best = 1e300;
  for (std::size_t i = 0; i < st.size(); ++i)
    for (std::size_t j = i + 1; j < st.size(); ++j)
      for (int a = -1; a <= 1; ++a)
        for (int b = -1; b <= 1; ++b)
          for (int c = -1; c <= 1; ++c) {
            const Vec3 shift{a * st.box.length(0), b * st.box.length(1), c * st.box.length(2)};
            const SegmentClosest q =
                closest_points(st.pos[i], st.axis(i), h, st.pos[j] + shift, st.axis(j), h);
            best = std::min(best, std::sqrt(q.dist2) - st.shape.diameter);
          }
  return best;
}

inline double phi_of(const State& st) {
  return static_cast<double>(st.size()) * st.shape.volume() / st.box.volume();
}

inline bool same_bits(const State& a, const State& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double va[7] = {a.pos[i].x,  a.pos[i].y,  a.pos[i].z, a.quat[i].w,
                          a.quat[i].x, a.quat[i].y, a.quat[i].z};
    const double vb[7] = {b.pos[i].x,  b.pos[i].y,  b.pos[i].z, b.quat[i].w,
                          b.quat[i].x, b.quat[i].y, b.quat[i].z};
    if (std::memcmp(va, vb, sizeof va) != 0) return false;
  }
  return true;
}

/// The runner's compress protocol on the library calls: RSA at phi_start in the box scaled up from
/// the cube of edge L at phi_target, then compress_to.
struct Prepared {
  State state;
  CompressReport rep;
};
inline Prepared compress_cube(double l, std::int64_t n, double phi_target, std::uint64_t seed, int threads,
                              std::int64_t step_max_steps = 20000, std::int64_t max_steps = 200000) {
  const RodShape shape = RodShape::uniform(1.0, l, 1.0);
  const double L = std::cbrt(static_cast<double>(n) * shape.volume() / phi_target);
  const double phi_start = std::min({phi_target, random_contact_phi(shape, 3.0), 0.25});  // as the config
  const double s = std::cbrt(phi_target / phi_start);
  ForceField ff;
  ff.pair = ContactParams{1.0, 2.0 / 7.0, 0.5, 0.5, 0.1, 0.01, true};  // minimize() drops all but k_n
  EngineOptions opt;
  opt.threads = threads;
  Simulation sim(rsa_rods(n, s * L, s * L, s * L, shape, seed), ff, opt);
  CompressSettings cs;
  cs.phi_target = phi_target;
  cs.step.max_steps = step_max_steps;
  cs.final_.max_steps = max_steps;
  cs.target_lengths = Vec3{L, L, L};
  Prepared p;
  p.rep = compress_to(sim, cs);
  p.state = sim.state();
  return p;
}

}  // namespace rodpile::testing
