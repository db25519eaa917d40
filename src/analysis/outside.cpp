#include "analysis/outside.hpp"

#include <cmath>

namespace rodpile::analysis {

OutsideCount count_outside(const State& st, double y_lo, double y_hi) {
  OutsideCount c;
  c.time = st.time;
  c.n = st.size();
  for (std::size_t i = 0; i < st.size(); ++i) {
    // The stored y: on an open axis it is the physical one; while y is still periodic (walls
    // present) the column is the wrapped one, which is also what Simulation::open_axis keeps when
    // the walls go, so no rod is outside before the collapse. The x and z images do not matter.
    const double y = st.pos[i].y;
    if (y < y_lo || y > y_hi) ++c.n_out;
  }
  c.f = c.n ? static_cast<double>(c.n_out) / static_cast<double>(c.n) : 0.0;
  return c;
}

OutsideCount count_outside_tube(const State& st, double cx, double cy, double R) {
  OutsideCount c;
  c.time = st.time;
  c.n = st.size();
  for (std::size_t i = 0; i < st.size(); ++i)
    if (std::hypot(st.pos[i].x - cx, st.pos[i].y - cy) > R) ++c.n_out;
  c.f = c.n ? static_cast<double>(c.n_out) / static_cast<double>(c.n) : 0.0;
  return c;
}

std::vector<OutsideCount> outside_series(const std::vector<State>& frames, double y_lo, double y_hi) {
  std::vector<OutsideCount> out;
  out.reserve(frames.size());
  for (const State& s : frames) out.push_back(count_outside(s, y_lo, y_hi));
  return out;
}

}  // namespace rodpile::analysis
