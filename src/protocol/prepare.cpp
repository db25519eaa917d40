#include "protocol/prepare.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>

#include "geometry/segment_distance.hpp"

namespace rodpile {

namespace {

constexpr double kPi = 3.14159265358979323846;

/// Periodic cell grid over pieces of the rods' backbones: each backbone is cut into k pieces of
/// length l/k <= 2 d; two rods closer than d have pieces whose midpoints are closer than
/// d + l/k, the cell edge (at least), so the 27 cells around each piece of a rod hold every rod
/// it can touch.
class PieceGrid {
 public:
  PieceGrid(const Box& box, const RodShape& shape) : box_(box) {
    const double l = shape.length;
    k_ = std::max(1, static_cast<int>(std::ceil(l / 2.0)));
    piece_ = l / k_;
    const double edge = shape.diameter + piece_;
    for (int a = 0; a < 3; ++a) {
      n_[a] = std::max(1, static_cast<int>(std::floor(box.length(a) / edge)));
      // Fewer than 3 cells: the 27-cell stencil would visit a cell twice; use one cell instead.
      if (n_[a] < 3) n_[a] = 1;
    }
    head_.assign(static_cast<std::size_t>(n_[0]) * n_[1] * n_[2], -1);
  }

  int pieces() const { return k_; }
  /// Midpoint of piece p of a rod at centre c, axis u [d].
  Vec3 piece_mid(const Vec3& c, const Vec3& u, int p) const {
    const double s = -0.5 * piece_ * (k_ - 1) + piece_ * p;
    return c + s * u;
  }

  void insert(std::int32_t rod, const Vec3& c, const Vec3& u) {
    for (int p = 0; p < k_; ++p) {
      const std::size_t cell = cell_of(piece_mid(c, u, p));
      next_.push_back(head_[cell]);
      owner_.push_back(rod);
      head_[cell] = static_cast<std::int32_t>(owner_.size() - 1);
    }
  }

  /// Calls f(rod) for every rod with a piece in the 27 cells around each piece of (c, u); a rod
  /// can be reported more than once. Stops early when f returns true; returns whether it did.
  template <class F>
  bool any_near(const Vec3& c, const Vec3& u, F&& f) const {
    for (int p = 0; p < k_; ++p) {
      int ic[3];
      cell_index(piece_mid(c, u, p), ic);
      for (int dx = -1; dx <= 1; ++dx) {
        if (n_[0] == 1 && dx != 0) continue;
        for (int dy = -1; dy <= 1; ++dy) {
          if (n_[1] == 1 && dy != 0) continue;
          for (int dz = -1; dz <= 1; ++dz) {
            if (n_[2] == 1 && dz != 0) continue;
            const int jx = (ic[0] + dx + n_[0]) % n_[0], jy = (ic[1] + dy + n_[1]) % n_[1],
                      jz = (ic[2] + dz + n_[2]) % n_[2];
            const std::size_t cell = (static_cast<std::size_t>(jz) * n_[1] + jy) * n_[0] + jx;
            for (std::int32_t e = head_[cell]; e >= 0; e = next_[e])
              if (f(owner_[e])) return true;
          }
        }
      }
    }
    return false;
  }

 private:
  void cell_index(const Vec3& x, int ic[3]) const {
    for (int a = 0; a < 3; ++a) {
      const double L = box_.length(a);
      double t = (x[a] - box_.lo[a]) / L;
      t -= std::floor(t);
      ic[a] = std::min(n_[a] - 1, static_cast<int>(t * n_[a]));
    }
  }
  std::size_t cell_of(const Vec3& x) const {
    int ic[3];
    cell_index(x, ic);
    return (static_cast<std::size_t>(ic[2]) * n_[1] + ic[1]) * n_[0] + ic[0];
  }

  Box box_;
  int k_ = 1;
  double piece_ = 0;
  int n_[3] = {1, 1, 1};
  std::vector<std::int32_t> head_, next_, owner_;
};

/// Backbone distance of two rods, minimum image [d].
double backbone_distance(const Box& box, const Vec3& ci, const Vec3& ui, const Vec3& cj, const Vec3& uj,
                         double h) {
  const Vec3 cj_img = ci + box.minimum_image(cj - ci);
  return std::sqrt(closest_points(ci, ui, h, cj_img, uj, h).dist2);
}

}  // namespace

namespace {
/// rsa_rods with trials drawn uniform in the box and kept only where inside(x, u) holds.
template <class Inside>
State rsa_where(std::int64_t n, double lx, double ly, double lz, const RodShape& shape, std::uint64_t seed,
                std::int64_t max_trials_per_rod, std::int64_t* trials, const char* advice, Inside inside) {
  State st;
  st.shape = shape;
  st.box.lo = {0, 0, 0};
  st.box.hi = {lx, ly, lz};
  st.box.periodic = {true, true, true};
  if (n > std::numeric_limits<std::int32_t>::max())
    throw std::runtime_error("rsa_rods: N = " + std::to_string(n) + " above 2^31 - 1");
  // The same hand-rolled uniform doubles as random_rods (independent of the standard library).
  std::mt19937_64 rng(seed);
  auto uniform = [&rng]() { return static_cast<double>(rng() >> 11) * 0x1.0p-53; };
  PieceGrid grid(st.box, shape);
  const double h = shape.half_length(), d = shape.diameter;
  std::vector<Vec3> centre, axis;
  centre.reserve(static_cast<std::size_t>(n));
  axis.reserve(static_cast<std::size_t>(n));
  std::vector<std::int64_t> stamp(static_cast<std::size_t>(n), -1);
  std::int64_t total = 0;
  for (std::int64_t i = 0; i < n; ++i) {
    std::int64_t t = 0;
    for (;; ++t) {
      if (t >= max_trials_per_rod)
        throw std::runtime_error(
            "random sequential addition: rod " + std::to_string(i) + " of " + std::to_string(n) +
            " found no free place in " + std::to_string(max_trials_per_rod) + " trials at phi = " +
            std::to_string(static_cast<double>(i) * shape.volume() / st.box.volume()) + " (" + advice + ")");
      const Vec3 x{lx * uniform(), ly * uniform(), lz * uniform()};
      const double cz = 2.0 * uniform() - 1.0;  // uniform axis on the sphere
      const double ph = 2.0 * kPi * uniform();
      const double sz = std::sqrt(std::max(0.0, 1.0 - cz * cz));
      const Vec3 u{sz * std::cos(ph), sz * std::sin(ph), cz};
      if (!inside(x, u)) continue;
      const std::int64_t trial_id = total + t;
      const bool hit = grid.any_near(x, u, [&](std::int32_t j) {
        if (stamp[j] == trial_id) return false;
        stamp[j] = trial_id;
        return backbone_distance(st.box, x, u, centre[j], axis[j], h) < d;
      });
      if (hit) continue;
      centre.push_back(x);
      axis.push_back(u);
      grid.insert(static_cast<std::int32_t>(i), x, u);
      st.add_rod(i, x, quat_from_axis(u));
      break;
    }
    total += t + 1;
  }
  if (trials) *trials = total;
  return st;
}
}  // namespace

State rsa_rods(std::int64_t n, double lx, double ly, double lz, const RodShape& shape, std::uint64_t seed,
               std::int64_t max_trials_per_rod, std::int64_t* trials) {
  return rsa_where(n, lx, ly, lz, shape, seed, max_trials_per_rod, trials, "lower prepare.phi_start",
                   [](const Vec3&, const Vec3&) { return true; });
}

State rsa_in_cylinder(std::int64_t n, double radius, double height, const RodShape& shape, std::uint64_t seed,
                      std::int64_t max_trials_per_rod, std::int64_t* trials) {
  const double D = 2.0 * radius, h = shape.half_length(), r = shape.radius();
  const auto inside = [&](const Vec3& x, const Vec3& u) {
    for (const double s : {-h, h}) {
      const Vec3 e = x + s * u;
      if (std::hypot(e.x - D, e.y - D) + r > radius || e.z - r < 0.0 || e.z + r > height) return false;
    }
    return true;
  };
  // Ten times the trials: most draws in the box fall outside the cylinder (it fills pi/32 of it).
  return rsa_where(n, 2.0 * D, 2.0 * D, 2.0 * height, shape, seed, 10 * max_trials_per_rod, trials,
                   "lower system.phi0, the pour's density in the tube", inside);
}

double smallest_gap(const State& st) {
  PieceGrid grid(st.box, st.shape);
  const std::size_t n = st.size();
  const double h = st.shape.half_length(), d = st.shape.diameter;
  std::vector<Vec3> axes(n);
  for (std::size_t i = 0; i < n; ++i) axes[i] = st.axis(i);
  double best = std::numeric_limits<double>::infinity();
  std::vector<std::int64_t> stamp(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    grid.any_near(st.pos[i], axes[i], [&](std::int32_t j) {
      if (static_cast<std::size_t>(j) >= i || stamp[j] == static_cast<std::int64_t>(i)) return false;
      stamp[j] = static_cast<std::int64_t>(i);
      best = std::min(best, backbone_distance(st.box, st.pos[i], axes[i], st.pos[j], axes[j], h) - d);
      return false;
    });
    grid.insert(static_cast<std::int32_t>(i), st.pos[i], axes[i]);
  }
  return best;
}

const char* stop_name(MinimizeStop s) {
  switch (s) {
    case MinimizeStop::overlap:
      return "overlap";
    case MinimizeStop::force:
      return "force";
    case MinimizeStop::steps:
      return "max_steps";
    case MinimizeStop::none:
      break;
  }
  return "none";
}

void rescale_to_phi(State& st, double phi) {
  const double phi_now = static_cast<double>(st.size()) * st.shape.volume() / st.box.volume();
  const double s = std::cbrt(phi_now / phi);
  const Vec3 lo = st.box.lo;
  for (int k = 0; k < 3; ++k) st.box.hi[k] = lo[k] + s * st.box.length(k);
  for (auto& x : st.pos) x = lo + s * (x - lo);
}

CompressReport compress_to(
    Simulation& sim, const CompressSettings& s, const std::function<void(const CompressStepResult&)>& on_step,
    const std::function<void(const MinimizeResult&)>& progress, const CompressResume* from,
    const std::function<void(const CompressProgress&, const FireState&)>& at_boundary) {
  CompressReport rep;
  auto phi_of = [&] {
    const State& st = sim.state();
    return static_cast<double>(st.size()) * st.shape.volume() / st.box.volume();
  };
  CompressProgress at;
  if (from) {
    at = from->where;
  } else {
    at.phi = phi_of();
    // The start is minimised too (RSA leaves none, a given state may have some).
    at.last = at.phi >= s.phi_target;
  }
  rep.phi_jam = at.phi_jam;
  rep.fire_steps = at.fire_steps;
  rep.step_count = at.steps_done;
  const FireState* fire_from = from ? &from->fire : nullptr;
  for (;;) {
    const MinimizeParams& mp = at.last ? s.final_ : s.step;
    CompressStepResult step;
    step.phi = at.phi;
    std::function<void(const FireState&)> hook;
    if (at_boundary) hook = [&](const FireState& f) { at_boundary(at, f); };
    step.r = sim.minimize(mp, progress, fire_from, hook);
    fire_from = nullptr;
    rep.fire_steps += step.r.steps;
    if (rep.phi_jam == 0 && step.r.max_overlap > s.step.max_overlap) rep.phi_jam = at.phi;
    rep.steps.push_back(step);
    ++rep.step_count;
    if (on_step) on_step(step);
    if (at.last) {
      rep.final_ = step.r;
      break;
    }
    // Once a step could not remove its overlaps the packing is jammed: smaller steps would only
    // repeat expensive minimisations that end jammed too, so go straight to phi_target.
    double phi = rep.phi_jam > 0 ? s.phi_target : std::min(s.phi_target, at.phi * (1.0 + s.growth));
    at.last = phi >= s.phi_target;
    State& st = sim.mutable_state();
    if (at.last && s.target_lengths[0] > 0) {
      const Vec3 lo = st.box.lo;
      Vec3 f;
      for (int k = 0; k < 3; ++k) f[k] = s.target_lengths[k] / st.box.length(k);
      for (int k = 0; k < 3; ++k) st.box.hi[k] = lo[k] + s.target_lengths[k];
      for (auto& x : st.pos)
        for (int k = 0; k < 3; ++k) x[k] = lo[k] + f[k] * (x[k] - lo[k]);
      phi = phi_of();
    } else {
      rescale_to_phi(st, phi);
    }
    sim.invalidate();
    at.phi = phi;
    at.phi_jam = rep.phi_jam;
    at.fire_steps = rep.fire_steps;
    at.steps_done = rep.step_count;
  }
  return rep;
}

}  // namespace rodpile
