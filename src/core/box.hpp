#pragma once
// Orthorhombic simulation box; each axis periodic or open.
#include <array>
#include <cmath>

#include "core/vec3.hpp"

namespace rodpile {

/// Nearest integer, ties to even: bitwise std::nearbyint in the default rounding mode, but inline.
/// std::nearbyint is a library call in a baseline x86-64 build (no SSE4.1), and the minimum image
/// calls it three times per pair; this made the l = 0 and l = 10 force loops 10-15 % faster.
inline double nearest_int(double x) {
  constexpr double kMagic = 6755399441055744.0;  // 1.5 * 2^52: adding it rounds to an integer
  if (!(std::fabs(x) < 2251799813685248.0)) return std::nearbyint(x);  // |x| >= 2^51 (or NaN)
  // Kept in this order without -ffast-math (IEEE semantics); copysign gives -0 for x in (-0.5, -0]
  // as std::nearbyint does.
  return std::copysign((x + kMagic) - kMagic, x);
}

struct Box {
  Vec3 lo{0, 0, 0};  ///< lower corner [d]
  Vec3 hi{1, 1, 1};  ///< upper corner [d]
  std::array<bool, 3> periodic{true, true, true};

  double length(int k) const { return hi[k] - lo[k]; }
  double volume() const { return length(0) * length(1) * length(2); }

  /// Minimum-image version of a separation vector (periodic axes only).
  Vec3 minimum_image(Vec3 d) const {
    for (int k = 0; k < 3; ++k) {
      if (!periodic[k]) continue;
      const double L = length(k);
      d[k] -= L * nearest_int(d[k] / L);
    }
    return d;
  }
};

}  // namespace rodpile
