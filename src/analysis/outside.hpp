#pragma once
// Fig. 4: the fraction f = N_out / N of rods that left the original box after the y walls went.
#include <cstddef>
#include <vector>

#include "core/state.hpp"

namespace rodpile::analysis {

struct OutsideCount {
  double time = 0;        ///< State::time [tau]
  std::size_t n = 0;      ///< rods
  std::size_t n_out = 0;  ///< rods whose centre of mass has y < y_lo or y > y_hi
  double f = 0;           ///< n_out / n
};

/// Count rods whose centre of mass lies outside the original extent [y_lo, y_hi] of the box in y.
/// The stored y is used: physical once y is open; while y is periodic it is the wrapped column
/// that the collapse starts from (Simulation::open_axis keeps it), so y image counters are ignored.
OutsideCount count_outside(const State& st, double y_lo, double y_hi);

/// The tube lift's count (docs/walls.md): rods whose centre of mass lies farther than R from the
/// vertical axis through (cx, cy).
OutsideCount count_outside_tube(const State& st, double cx, double cy, double R);

/// f(t) for a sequence of frames.
std::vector<OutsideCount> outside_series(const std::vector<State>& frames, double y_lo, double y_hi);

}  // namespace rodpile::analysis
