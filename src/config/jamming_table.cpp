#include "config/jamming_table.hpp"

#include <array>
#include <limits>

#include "core/state.hpp"

namespace rodpile {

namespace {

struct Point {
  double length, phi;
};

// results/jamming/ (scripts/plots/jamming_curve.py prints this table): backbone length, mean phi_J.
constexpr std::array<Point, 6> kCompress{
    {{0.1, 0.6704}, {2, 0.6495}, {5, 0.5466}, {10, 0.4092}, {20, 0.2507}, {40, 0.1297}}};
constexpr std::array<Point, 6> kInflate{
    {{0.1, 0.6707}, {2, 0.6568}, {5, 0.5409}, {10, 0.3918}, {20, 0.2143}, {40, 0.0883}}};

template <std::size_t K>
double lookup(const std::array<Point, K>& t, double l) {
  if (l < t.front().length) return std::numeric_limits<double>::quiet_NaN();  // not measured
  if (l >= t.back().length) {
    // Keep the longest rods' mean random-contact number phi v_ex / v_p.
    const RodShape a = RodShape::uniform(1.0, t.back().length, 1.0), b = RodShape::uniform(1.0, l, 1.0);
    const double c = t.back().phi * excluded_volume(a) / a.volume();
    return c * b.volume() / excluded_volume(b);
  }
  for (std::size_t k = 1; k < K; ++k)
    if (l <= t[k].length) {
      const double x =
          (std::log(l) - std::log(t[k - 1].length)) / (std::log(t[k].length) - std::log(t[k - 1].length));
      return t[k - 1].phi + x * (t[k].phi - t[k - 1].phi);
    }
  return t.back().phi;
}

}  // namespace

double measured_jamming_phi(const std::string& protocol, double length) {
  if (protocol == "compress") return lookup(kCompress, length);
  if (protocol == "inflate") return lookup(kInflate, length);
  return std::numeric_limits<double>::quiet_NaN();
}

}  // namespace rodpile
