// FIRE energy minimisation over positions and orientations of the rods.
#include <algorithm>
#include <cmath>
#include <string>

#include "core/errors.hpp"
#include "engine/simulation.hpp"

namespace rodpile {

MinimizeResult Simulation::minimize(const MinimizeParams& p,
                                    const std::function<void(const MinimizeResult&)>& progress,
                                    const FireState* from,
                                    const std::function<void(const FireState&)>& at_boundary) {
  // The loops below work on st_, force_ and torque_ (state order, so the sums keep their order):
  // each evaluation reads st_ in and writes the forces out (sync_in, sync_out: O(N) each).
  sync_out();
  const ForceField saved = ff_;
  ForceField fl;
  fl.pair = ff_.pair;
  fl.pair.kt = 0;
  fl.pair.cn = 0;
  fl.pair.ct = 0;
  fl.pair.mu = 0;
  fl.pair.gamma = 0;
  fl.floor_enabled = false;  // and no walls (fl.walls is empty)
  fl.gravity = Vec3{};
  ff_ = fl;
  update_walls();
  const bool saved_check = opt_.check_overlap;
  opt_.check_overlap = false;
  store_.clear_springs();

  const std::size_t n = st_.size();
  // Mass-weighted generalised velocities: translation with m, rotation with I_perp (frictionless
  // normal forces act through the backbone, so they exert no torque about the axis).
  const double m = st_.shape.mass, I = st_.shape.inertia_perp;
  const double h = st_.shape.half_length();
  FireState fs;
  if (from) {
    if (from->v.size() != n || from->w.size() != n)
      throw InputError("FIRE state for " + std::to_string(from->v.size()) + " rods, the simulation holds " +
                       std::to_string(n));
    fs = *from;
  } else {
    fs.v.assign(n, Vec3{});
    fs.w.assign(n, Vec3{});
    fs.dt = p.dt_start;
    fs.alpha = p.alpha_start;
  }
  std::vector<Vec3>& v = fs.v;
  std::vector<Vec3>& w = fs.w;
  double& dt = fs.dt;
  double& alpha = fs.alpha;
  int& since_negative = fs.since_negative;
  MinimizeResult r;

  auto measure = [&]() {
    r.max_force = 0;
    r.max_torque = 0;
    for (std::size_t i = 0; i < n; ++i) {
      r.max_force = std::max(r.max_force, norm(force_[i]));
      r.max_torque = std::max(r.max_torque, norm(torque_[i]));
    }
    r.max_overlap = 0;
    r.energy = 0;
    pl_.visit_in_order([&](std::int32_t q) {
      if (!store_.pact[q]) return;
      const double o = store_.pdat[q].overlap;
      r.max_overlap = std::max(r.max_overlap, o);
      r.energy += 0.5 * ff_.pair.kn * o * o;
    });
    // The first criterion met, in the order of MinimizeParams' doc comment.
    if (r.max_overlap <= p.max_overlap)
      r.stop = MinimizeStop::overlap;
    else if (r.max_force <= p.force_tol && r.max_torque <= p.force_tol)
      r.stop = MinimizeStop::force;
    r.converged = r.stop != MinimizeStop::none;
  };

  const auto evaluate = [&] {
    in_stale_ = true;
    compute_forces(0.0);
    sync_out();
  };
  // The forces of the state held: at a boundary taken from an earlier minimisation they are
  // those it had evaluated there (the evaluation depends on the positions alone).
  evaluate();
  measure();
  for (r.steps = fs.steps; r.steps < p.max_steps && !r.converged; ++r.steps) {
    if (at_boundary) {
      fs.steps = r.steps;
      at_boundary(fs);
    }
    double P = 0, vv = 0, ff = 0;
    for (std::size_t i = 0; i < n; ++i) {
      P += dot(force_[i], v[i]) + dot(torque_[i], w[i]);
      vv += m * norm2(v[i]) + I * norm2(w[i]);
      ff += norm2(force_[i]) / m + norm2(torque_[i]) / I;
    }
    if (P > 0) {
      const double scale = ff > 0 ? alpha * std::sqrt(vv / ff) : 0.0;
      for (std::size_t i = 0; i < n; ++i) {
        v[i] = (1 - alpha) * v[i] + (scale / m) * force_[i];
        w[i] = (1 - alpha) * w[i] + (scale / I) * torque_[i];
      }
      if (++since_negative > p.n_min) {
        dt = std::min(dt * p.f_inc, p.dt_max);
        alpha *= p.f_alpha;
      }
    } else {
      for (std::size_t i = 0; i < n; ++i) v[i] = w[i] = Vec3{};
      since_negative = 0;
      dt *= p.f_dec;
      alpha = p.alpha_start;
    }
    // Semi-implicit Euler step, with every rod tip's move capped at max_move.
    double vmax = 0;
    for (std::size_t i = 0; i < n; ++i) {
      v[i] += (dt / m) * force_[i];
      w[i] += (dt / I) * torque_[i];
      vmax = std::max(vmax, norm(v[i]) + h * norm(w[i]));
    }
    const double step_dt = vmax * dt > p.max_move ? p.max_move / vmax : dt;
#pragma omp parallel for schedule(static) if (n > 256)
    for (std::size_t i = 0; i < n; ++i) {
      st_.pos[i] += step_dt * v[i];
      st_.quat[i] = normalized(quat_from_rotation_vector(step_dt * w[i]) * st_.quat[i]);
    }
    wrap_positions();
    evaluate();
    measure();
    if (progress && r.steps % 1000 == 0) progress(r);
  }

  if (!r.converged) r.stop = MinimizeStop::steps;
  for (std::size_t i = 0; i < n; ++i) st_.vel[i] = st_.angmom[i] = Vec3{};
  in_stale_ = true;
  store_.clear_springs();  // mu = 0 above: nothing slipped, nothing kept
  ff_ = saved;
  update_walls();  // the walls come back without histories
  opt_.check_overlap = saved_check;
  forces_valid_ = false;
  return r;
}

}  // namespace rodpile
