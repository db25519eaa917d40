#include "engine/simulation.hpp"

#include <omp.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <unordered_map>

#include "core/reserve.hpp"
#include "engine/pair_batch.hpp"
#include "engine/rod_pass.hpp"
#include "engine/stage_timers.hpp"
#include "geometry/segment_distance.hpp"
#include "physics/rigid_body.hpp"

namespace rodpile {

namespace {

using pair::eval_pair;
using pair::MinImage;
using pair::PairEval;
using pair::rod_kin;
using pair::RodKin;

/// Below this many rods (or pairs) loops run serially: a fork/join costs more than the work.
/// Results do not depend on it (every loop is order-independent or sums in a fixed order).
constexpr std::size_t kParallelMin = 256;

/// Rounding margin of the exact pair skip [d]: far above the round-off of distances and
/// displacements for coordinates up to ~1e5 d (relative round-off 1e-16 of |x|, a few times).
constexpr double kSkipMargin = 1e-9;

/// Lap timer of the benchmark stage timers (engine/stage_timers.hpp); a no-op when they are off.
struct StageLap {
  bool on = perf::stage_timers_enabled();
  double t = on ? perf::now_seconds() : 0.0;
  void lap(perf::Stage s) {
    if (!on) return;
    const double now = perf::now_seconds();
    perf::add_stage_time(s, now - t);
    t = now;
  }
};

/// Critical step of the explicit scheme for a damped oscillator (k, m, c):
/// dt_c = (2/w0)(sqrt(1 + z^2) - z), w0 = sqrt(k/m), z = c / (2 sqrt(k m)).
double oscillator_dt(double k, double m, double c) {
  if (k <= 0.0) return std::numeric_limits<double>::infinity();
  const double w0 = std::sqrt(k / m);
  const double z = c / (2.0 * std::sqrt(k * m));
  return 2.0 / w0 * (std::sqrt(1.0 + z * z) - z);
}

/// Scratch of the force loop, reused between evaluations (no allocation per step). One per
/// calling thread, so independent Simulations in different threads do not share it.
thread_local std::vector<RodKin> tl_kin;

/// Rod a of `to` takes the dynamic state of rod b of `from` (what the engine's internal copy holds).
inline void copy_dynamics(State& to, std::size_t a, const State& from, std::size_t b) {
  to.pos[a] = from.pos[b];
  to.quat[a] = from.quat[b];
  to.vel[a] = from.vel[b];
  to.angmom[a] = from.angmom[b];
  to.image[a] = from.image[b];
}

inline int floor_sites(const RodShape& s) { return s.length > 0.0 ? 2 : 1; }
/// A touching site's evaluation into its slot (the spring e advanced is fs.xi already).
inline void record_wall_contact(WallSlot& fs, const WallEval& e) {
  fs.active = true;
  fs.sliding = e.cf.sliding;
  fs.spring_cap = e.cf.spring_cap;
  fs.opening = e.cf.opening;
  fs.overlap = e.overlap;
  if (e.cf.slip > 0.0) fs.slip += e.cf.slip;
}
/// The wall slots' layout for these walls (a slot per rod and site).
ContactStore::Sites wall_sites_of(const std::vector<Wall>& walls) {
  ContactStore::Sites out;
  for (const Wall& w : walls) out.push_back(wall_sites(w));
  return out;
}
/// Centre of end cap `cap` (0: at -h, 1: at +h) of a rod with centre x and axis u [d].
inline Vec3 cap_centre(const Vec3& x, double h, int cap, const Vec3& u) {
  return x + (cap == 0 ? -h : h) * u;
}

}  // namespace

template <class F>
void Simulation::visit_wall_contacts(F&& f) const {
  const double h = st_.shape.half_length(), radius = st_.shape.radius();
  std::size_t at = walls_.size();
  Vec3 shift, vw;
  store_.visit_wall_contacts(pl_, [&](std::size_t i, std::size_t w, int c, const WallSlot& s) {
    if (w != at) {  // the walls' motion at this state's time, once per wall
      at = w;
      shift = wall_shift(walls_[w], st_.time);
      vw = wall_velocity(walls_[w], st_.time);
    }
    Vec3 xi = s.xi;
    if (c >= kCapSites) {  // a plate's edge or a cone's rim: its site moves along the backbone
      const WallSite es = wall_site(walls_[w], shift, st_.pos[i], st_.axis(i), h, radius, c);
      const WallEval e = es.g.touching ? wall_contact(walls_[w], es.g, vw, radius, st_.pos[i], es.site,
                                                      st_.vel[i], st_.omega(i), xi, 0.0)
                                       : WallEval{};
      f(i, w, c, s, e, es.s);
      return;
    }
    const WallEval e =
        eval_wall(walls_[w], shift, vw, radius, st_.pos[i], cap_centre(st_.pos[i], h, c, st_.axis(i)),
                  st_.vel[i], st_.omega(i), xi, 0.0);
    f(i, w, c, s, e, c == 0 ? -h : h);
  });
}

double stability_limit_dt(const RodShape& s, const ForceField& ff) {
  const double h = s.half_length(), r = s.radius();
  const double m_tip = 1.0 / (1.0 / s.mass + h * h / s.inertia_perp);
  const double m_tan = 1.0 / (1.0 / s.mass + h * h / s.inertia_perp + r * r / s.inertia_axial);
  double dt = oscillator_dt(ff.pair.kn, 0.5 * m_tip, ff.pair.cn);
  dt = std::min(dt, oscillator_dt(ff.pair.kt, 0.5 * m_tan, ff.pair.ct));
  for (const Wall& w : walls_of(ff)) {
    dt = std::min(dt, oscillator_dt(w.law.kn, m_tip, w.law.cn));
    dt = std::min(dt, oscillator_dt(w.law.kt, m_tan, w.law.ct));
  }
  return dt;
}

std::vector<Wall> walls_of(const ForceField& ff) {
  std::vector<Wall> out;
  if (ff.floor_enabled) {
    Wall f;
    f.id = 0;
    f.name = "floor";
    f.origin = Vec3{0, 0, ff.floor_z};
    f.law = ff.floor;
    out.push_back(f);
  }
  out.insert(out.end(), ff.walls.begin(), ff.walls.end());
  return out;
}

void Simulation::update_walls() {
  std::vector<Wall> nw = walls_of(ff_);
  std::vector<int> old_ids, new_ids;
  for (const Wall& w : walls_) old_ids.push_back(w.id);
  for (const Wall& w : nw) new_ids.push_back(w.id);
  store_.remap_walls(st_.size(), old_ids, new_ids, wall_sites_of(nw));
  walls_ = std::move(nw);
}

Simulation::Simulation(State state, ForceField ff, EngineOptions opt)
    : st_(std::move(state)), ff_(ff), opt_(opt), nbr_(opt.skin) {
  validate();
  if (opt_.threads > 0) omp_set_num_threads(opt_.threads);
  walls_ = walls_of(ff_);
  store_.reset(st_.size(), wall_sites_of(walls_));
  force_.assign(st_.size(), Vec3{});
  torque_.assign(st_.size(), Vec3{});
  wrap_positions();
  compute_forces(0.0);  // so thermo(), contacts() and the first kick see the initial state
}

void Simulation::validate() const {
  std::ostringstream err;
  const RodShape& s = st_.shape;
  if (!(s.diameter > 0.0) || !std::isfinite(s.diameter))
    err << "rod diameter d = " << s.diameter << " is invalid: must be > 0\n";
  if (!(s.length >= 0.0) || !std::isfinite(s.length))
    err << "rod length l = " << s.length << " is invalid: must be >= 0\n";
  if (!(s.mass > 0.0) || !(s.inertia_perp > 0.0) || !(s.inertia_axial > 0.0))
    err << "rod mass/inertia (m = " << s.mass << ", I_perp = " << s.inertia_perp
        << ", I_par = " << s.inertia_axial << ") must be > 0\n";
  if (!(opt_.dt > 0.0) || !std::isfinite(opt_.dt)) err << "time step dt = " << opt_.dt << " must be > 0\n";
  if (!(opt_.skin > 0.0)) err << "neighbour skin = " << opt_.skin << " must be > 0\n";
  for (int k = 0; k < 3; ++k) {
    const double L = st_.box.length(k);
    if (!(L > 0.0) || !std::isfinite(L))
      err << "box length along axis "
          << "xyz"[k] << " = " << L << " must be > 0\n";
    const double need = 2.0 * (s.length + s.diameter + opt_.skin);
    if (st_.box.periodic[k] && L < need)
      err << "rod too long for the periodic box: L_"
          << "xyz"[k] << " = " << L << " but a periodic axis needs L >= 2(l + d + skin) = " << need << "\n";
  }
  const std::size_t n = st_.size();
  if (st_.id.size() != n || st_.quat.size() != n || st_.vel.size() != n || st_.angmom.size() != n ||
      st_.image.size() != n)
    err << "state arrays have inconsistent sizes\n";
  for (std::size_t i = 0; i < n && i < st_.quat.size() && i < st_.vel.size() && i < st_.angmom.size(); ++i) {
    const Quat& q = st_.quat[i];
    if (!isfinite(st_.pos[i]) || !isfinite(st_.vel[i]) || !isfinite(st_.angmom[i]) || !std::isfinite(q.w) ||
        !std::isfinite(q.x) || !std::isfinite(q.y) || !std::isfinite(q.z)) {
      err << "rod id " << st_.id[i] << " has a non-finite (NaN/inf) position, orientation or velocity\n";
      break;
    }
    if (std::fabs(norm(q) - 1.0) > 1e-6) {
      err << "rod id " << st_.id[i] << " has a non-unit orientation quaternion (|q| = " << norm(q) << ")\n";
      break;
    }
  }
  for (const ContactParams* p : {&ff_.pair, &ff_.floor}) {
    if (!(p->kn > 0.0) || p->kt < 0.0 || p->cn < 0.0 || p->ct < 0.0 || p->mu < 0.0 || p->gamma < 0.0)
      err << "contact parameters must satisfy kn > 0, kt, cn, ct, mu, gamma >= 0\n";
  }
  if (!isfinite(ff_.gravity)) err << "gravity must be finite\n";
  if (ff_.floor_enabled && !std::isfinite(ff_.floor_z)) err << "floor height must be finite\n";
  for (std::size_t k = 0; k < ff_.walls.size(); ++k) {
    const Wall& w = ff_.walls[k];
    const std::string who = "wall '" + w.name + "' (id " + std::to_string(w.id) + ")";
    if (w.id <= 0) err << who << ": id must be > 0 (0 is the floor)\n";
    for (std::size_t o = 0; o < k; ++o)
      if (ff_.walls[o].id == w.id) err << who << ": id used twice\n";
    const ContactParams& p = w.law;
    if (!(p.kn > 0.0) || p.kt < 0.0 || p.cn < 0.0 || p.ct < 0.0 || p.mu < 0.0 || p.gamma < 0.0)
      err << who << ": contact parameters must satisfy kn > 0, kt, cn, ct, mu, gamma >= 0\n";
    if (!isfinite(w.origin) || !isfinite(w.normal) || !isfinite(w.velocity) || !std::isfinite(w.radius) ||
        !std::isfinite(w.slope) || std::isnan(w.z_lo) || std::isnan(w.z_hi) || std::isnan(w.move_start) ||
        std::isnan(w.move_stop))
      err << who
          << ": geometry and motion must be finite (z_lo, z_hi, move_start and move_stop may be inf)\n";
    if (w.shape != WallShape::cone && std::fabs(norm(w.normal) - 1.0) > 1e-12)
      err << who << ": the plane's normal must be a unit vector (|n| = " << norm(w.normal) << ")\n";
    if (w.shape == WallShape::rect &&
        (std::fabs(norm(w.edge_u) - 1.0) > 1e-12 || std::fabs(dot(w.edge_u, w.normal)) > 1e-12 ||
         !(w.half_u > 0.0) || !(w.half_v > 0.0) || !std::isfinite(w.half_u) || !std::isfinite(w.half_v)))
      err << who << ": a rectangle needs a unit edge_u normal to its normal and finite half sides > 0\n";
    if (w.shape == WallShape::cone && !(w.radius > 0.0)) err << who << ": radius must be > 0\n";
    if (w.shape == WallShape::cone && !(w.z_lo < w.z_hi)) err << who << ": z_lo must be below z_hi\n";
  }
  if (err.tellp() == 0 && !opt_.allow_large_dt) {
    const double lim = 0.5 * stability_limit_dt(s, ff_);
    if (opt_.dt > lim)
      err << "time step dt = " << opt_.dt << " exceeds the stability limit " << lim
          << " (half the critical step of the stiffest contact with the smallest effective mass, see "
             "docs/model.md);"
             " use a smaller dt or set integration.allow_large_dt = true\n";
  }
  const std::string msg = err.str();
  if (!msg.empty()) throw InputError(msg.substr(0, msg.size() - 1));
}

void Simulation::set_force_field(const ForceField& ff) {
  if (ff == ff_) return;  // keeps the saved forces of a restored checkpoint valid
  sync_out();             // validate() reads st_
  ff_ = ff;
  validate();
  update_walls();
  forces_valid_ = false;
}

void Simulation::invalidate() {
  sync_out();
  in_stale_ = true;
  nbr_.invalidate();
  forces_valid_ = false;
  if (!store_.fits(st_.size(), wall_sites_of(walls_))) store_.reset_walls(st_.size(), wall_sites_of(walls_));
  force_.resize(st_.size());
  torque_.resize(st_.size());
  wrap_positions();
}

void Simulation::wrap_positions() {
  for (std::size_t i = 0; i < st_.size(); ++i) rodpass::wrap_rod(st_, i);
}

void Simulation::sync_out() const {
  if (!out_stale_) return;
  const std::size_t n = in_.size();
  const std::int32_t* const perm = pl_.perm.data();
#pragma omp parallel for schedule(static) if (n > kParallelMin)
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = static_cast<std::size_t>(perm[k]);
    copy_dynamics(st_, i, in_, k);
    force_[i] = fk_[k];
    torque_[i] = tk_[k];
  }
  out_stale_ = false;
}

void Simulation::sync_in() {
  if (!in_stale_) return;
  const std::size_t n = st_.size();
  if (pl_.perm.size() != n) {  // no layout for this many rods yet: identity until the next relayout
    pl_.identity(n);
    store_.reset(n, wall_sites_of(walls_));  // histories of another rod count cannot be carried over
    layout_build_ = -1;
  }
  in_.box = st_.box;
  in_.shape = st_.shape;
  in_.pos.resize(n);
  in_.quat.resize(n);
  in_.vel.resize(n);
  in_.angmom.resize(n);
  in_.image.resize(n);
  fk_.resize(n);
  tk_.resize(n);
  force_.resize(n);
  torque_.resize(n);
  const std::int32_t* const perm = pl_.perm.data();
#pragma omp parallel for schedule(static) if (n > kParallelMin)
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t i = static_cast<std::size_t>(perm[k]);
    copy_dynamics(in_, k, st_, i);
    fk_[k] = force_[i];
    tk_[k] = torque_[i];
  }
  in_stale_ = false;
}

void Simulation::ensure_neighbors() {
  sync_out();  // the list reads st_
  // Re-lay the pairs only after a new list build (or when none was laid out for this list yet).
  if (!nbr_.update(st_) && nbr_.stats().builds == layout_build_) return;
  relayout();
}

void Simulation::relayout() {
  sync_out();  // in_ follows the new internal order: written out in the old one, read back in the new
  layout_build_ = nbr_.stats().builds;
  const auto& pairs = nbr_.pairs();  // state indices, i < j, sorted by (i, j)
  const std::size_t np = pairs.size();
  const std::size_t n = st_.size();
  // The contacts of the old list, by their rods, to carry their histories over.
  store_.begin_relayout(pl_);
  // New internal order, and the pairs sorted by (smaller, larger) internal index: bucketed by the
  // smaller, each bucket sorted by the larger.
  lay_.old_rank.swap(pl_.rank);
  pl_.perm = nbr_.order();
  pl_.rank.assign(n, 0);
  for (std::size_t k = 0; k < n; ++k) pl_.rank[pl_.perm[k]] = static_cast<std::int32_t>(k);
  store_.follow_rods(lay_.old_rank, pl_.perm);
  // Scratch kept between rebuilds (no page faults on fresh allocations at every rebuild).
  std::vector<std::int32_t>& start = lay_.start;
  std::vector<std::int32_t>& at = lay_.at;  // pair (index into pairs) at each slot position
  std::vector<std::int32_t>& slot_of = lay_.slot_of;
  std::vector<std::int32_t>& fill = lay_.fill;
  start.assign(n + 1, 0);
  for (const auto& pr : pairs) ++start[std::min(pl_.rank[pr.first], pl_.rank[pr.second]) + 1];
  for (std::size_t k = 0; k < n; ++k) start[k + 1] += start[k];
  resize_with_slack(at, np);
  fill.assign(start.begin(), start.end() - 1);
  for (std::size_t p = 0; p < np; ++p)
    at[fill[std::min(pl_.rank[pairs[p].first], pl_.rank[pairs[p].second])]++] = static_cast<std::int32_t>(p);
  const auto hi_rank = [&](std::int32_t p) {
    return std::max(pl_.rank[pairs[p].first], pl_.rank[pairs[p].second]);
  };
  for (std::size_t k = 0; k < n; ++k)
    std::sort(at.begin() + start[k], at.begin() + start[k + 1],
              [&](std::int32_t x, std::int32_t y) { return hi_rank(x) < hi_rank(y); });
  resize_with_slack(slot_of, np);
  for (std::size_t q = 0; q < np; ++q) slot_of[at[q]] = static_cast<std::int32_t>(q);

  std::vector<PairIdx>& pij = lay_.pij;
  resize_with_slack(pij, np);
  for (std::size_t q = 0; q < np; ++q) pij[q] = {pl_.rank[pairs[at[q]].first], pl_.rank[pairs[at[q]].second]};
  pl_.pij.swap(pij);
  store_.carry_pairs(pairs, slot_of);
  // Reference configuration and gaps for the pair skipping of compute_forces: the list's own
  // build configuration and its distances then (so they agree even if the rods moved since).
  const double d = st_.shape.diameter;
  ref_x_.resize(n);
  ref_u_.resize(n);
  for (std::size_t k = 0; k < n; ++k) {
    ref_x_[k] = nbr_.ref_pos()[pl_.perm[k]];
    ref_u_[k] = nbr_.ref_axis()[pl_.perm[k]];
  }
  resize_with_slack(gap0_, np);
  const std::vector<double>& dist2 = nbr_.pair_dist2();
  for (std::size_t p = 0; p < np; ++p) gap0_[slot_of[p]] = std::sqrt(dist2[p]) - d;
  // Gather lists per internal rod. Filled in pair order, so each rod's entries come ordered by the
  // partner's state index: the same summation order for any internal order and thread count.
  pl_.csr_off.assign(n + 1, 0);
  for (const auto& pr : pairs) {
    ++pl_.csr_off[pl_.rank[pr.first] + 1];
    ++pl_.csr_off[pl_.rank[pr.second] + 1];
  }
  for (std::size_t k = 0; k < n; ++k) pl_.csr_off[k + 1] += pl_.csr_off[k];
  resize_with_slack(pl_.csr, static_cast<std::size_t>(pl_.csr_off[n]));
  fill.assign(pl_.csr_off.begin(), pl_.csr_off.end() - 1);
  resize_with_slack(epos_, np);
  for (std::size_t p = 0; p < np; ++p) {
    const std::int32_t ei = fill[pl_.rank[pairs[p].first]]++, ej = fill[pl_.rank[pairs[p].second]]++;
    pl_.csr[ei] = 2 * slot_of[p];
    pl_.csr[ej] = 2 * slot_of[p] + 1;
    epos_[slot_of[p]] = {ei, ej};
  }
  // Gather entries: zero except for pairs in contact (those carried over are rewritten or zeroed
  // by the next pair loop, since the skip never passes over a touching pair).
  assign_with_slack(gout_, pl_.csr.size(), GatherEntry{});
  in_stale_ = true;
  sync_in();
}

std::int64_t Simulation::compute_forces(double dt_spring, const Integrate* step) {
  StageLap timer;
  // Only a missing or stale reference (first call, new box or shape, restored backup) takes the
  // list's full update here; otherwise its displacement test is fused into the rod-record pass.
  if (!nbr_.reference_valid(st_) || nbr_.stats().builds != layout_build_) ensure_neighbors();
  sync_in();
  timer.lap(perf::kNeighbor);
  const std::size_t n = st_.size();
  std::vector<RodKin>& kin_vec = tl_kin;
  if (kin_vec.size() < n) kin_vec.resize(n);
  RodKin* const kin = kin_vec.data();
  if (disp_.size() < n) disp_.resize(n);
  double* const disp = disp_.data();
  const double h = st_.shape.half_length(), d = st_.shape.diameter;
  const MinImage mi(st_.box);
  // Rod records in internal order, and the largest displacement of each rod's backbone
  // points since the build: the list's rebuild test (NeighborList::needs_rebuild, same formula)
  // and the pair skip below both use it.
  const double limit = nbr_.rebuild_limit();
  const pair::BatchIsa isa = pair::batch_isa();
  const auto gather_rods = [&](const Integrate* drift) {
    // (the arrays read here after a rebuild: relayout replaces the references)
    const rodpass::RodPassArrays rods{&in_, fk_.data(), tk_.data(), ref_x_.data(), ref_u_.data(), kin, disp};
    // Blocks of rods, each four at a time (rodpass::rod_pass, the bits of rod_record per rod).
    constexpr std::size_t kRodBlock = 256;
    const std::size_t nb = (n + kRodBlock - 1) / kRodBlock;
    bool moved = false;
#pragma omp parallel for schedule(static) reduction(|| : moved) if (n > kParallelMin)
    for (std::size_t b = 0; b < nb; ++b) {
      // Also true for a NaN displacement (rod_pass's contract): the build then reports it.
      if (rodpass::rod_pass(rods, b * kRodBlock, std::min(n, (b + 1) * kRodBlock), drift, mi, h, limit, isa))
        moved = true;
    }
    return moved;
  };
  if (step != nullptr) out_stale_ = true;
  // Some rod past skin/2 calls for a rebuild by the list's own rule; the exact per-pair test
  // defers it while only a few rods moved that far and none came near an unlisted partner.
  if (gather_rods(step) && !nbr_.covers_moved(n, disp, pl_.perm.data(), pl_.rank.data())) {
    timer.lap(perf::kPairs);
    sync_out();
    nbr_.build(st_);
    relayout();
    gather_rods(nullptr);  // already moved: the records only, in the new order
    timer.lap(perf::kNeighbor);
  }

  const ContactParams pp = ff_.pair;
  const std::int64_t ns = static_cast<std::int64_t>(pl_.pij.size());
  const PairIdx* const pij = pl_.pij.data();
  std::uint8_t* const pact = store_.pact.data();
  PairData* const pdat = store_.pdat.data();
  double* const pslip = store_.pslip.data();
  const std::int32_t* const perm = pl_.perm.data();
  const PairIdx* const epos = epos_.data();
  GatherEntry* const gout = gout_.data();
  const double* const gap0 = gap0_.data();
  // Walls at the time of this evaluation (after the drift: the step's end time).
  const std::size_t nwall = walls_.size();
  const double t_eval = st_.time + (step != nullptr ? step->dt : 0.0);
  // level: a plane with normal exactly (0, 0, 1), such as the floor, whose gap is site.z - z0
  // (what wall_gap gives it, bit for bit, at a fraction of the cost).
  // extra: the sites beyond the caps (a plate's edges, within reach of its centre; a cone's rims).
  struct WallNow {
    Vec3 shift, vel;
    double z0 = 0;
    bool level = false;
    int extra = 0;
    std::size_t off = 0;  // the wall's first slot in a rod's
    Vec3 centre;
    double reach2 = 0;  // a rod centre further than sqrt(reach2) from the plate's centre touches no edge
    bool rims = false;
    double rim_z[2] = {0, 0};  // the rims' heights now (infinite for an unbounded side)
  };
  WallNow wall_now[8];
  std::vector<WallNow> wall_now_big;
  WallNow* const wnow = nwall <= 8 ? wall_now : (wall_now_big.resize(nwall), wall_now_big.data());
  for (std::size_t w = 0; w < nwall; ++w) {
    const Wall& wl = walls_[w];
    const Vec3 sh = wall_shift(wl, t_eval);
    WallNow& wn = wnow[w];
    wn.shift = sh;
    wn.vel = wall_velocity(wl, t_eval);
    wn.z0 = wl.origin.z + sh.z;
    wn.level = wl.shape == WallShape::plane && wl.normal.x == 0.0 && wl.normal.y == 0.0 && wl.normal.z == 1.0;
    wn.extra = wl.shape != WallShape::rect     ? wall_sites(wl) - kCapSites
               : st_.shape.half_length() > 0.0 ? kRectEdgeSites
                                               : 0;
    wn.off = store_.offset(w);
    wn.centre = wl.origin + sh;
    const double reach = st_.shape.half_length() + st_.shape.radius() + std::hypot(wl.half_u, wl.half_v);
    // (a margin far above the rounding of the test; the rims have no such bound)
    wn.reach2 =
        wl.shape == WallShape::rect ? 1.0000001 * reach * reach : std::numeric_limits<double>::infinity();
    wn.rims = has_rims(wl);
    wn.rim_z[0] = wl.z_lo + sh.z;
    wn.rim_z[1] = wl.z_hi + sh.z;
  }
  const std::size_t wstride = store_.stride();
  const Wall* const walls = walls_.data();
  WallSlot* const wslot = store_.wslot.data();
  const int nsites = floor_sites(st_.shape);
  const double radius = st_.shape.radius();
  const Vec3 weight = st_.shape.mass * ff_.gravity;
  double worst = 0;
  std::int64_t bad = std::numeric_limits<std::int64_t>::max();

  // Pairs in blocks of kBlock; within a block the listed pairs that survive the two cheap rejects
  // go to a PairBatch and are evaluated four at a time. Each thread takes one contiguous range of
  // blocks (static schedule): a pair's j-side gather entry sits among the entries of the rods
  // that follow i, so threads on neighbouring blocks (a dynamic schedule) kept writing the same
  // cache lines, and 2 threads ran no faster than one (l = 40, N = 6144: 2.9e6 rod-steps/s
  // either way; static: 5.6e6).
  constexpr std::int64_t kBlock = 512;
  const std::int64_t nblocks = (ns + kBlock - 1) / kBlock;

  // One parallel region for the pair loop and the per-rod gather. The arrays' addresses are
  // private copies (firstprivate): shared ones live in OpenMP's frame, and the loop's byte stores
  // (pact) may alias any memory, so each would be reloaded after every such store.
#pragma omp parallel if (n > kParallelMin) firstprivate(kin, disp, pij, pact, pdat, epos, gout, gap0, perm, \
                                                        pslip, walls, wslot, wnow, nwall, radius, nsites)
  {
    const pair::PairArrays arrays{kin, pdat, pact, epos, gout, pslip};
    pair::PairBatch batch;
    const auto flush = [&] {
      if (batch.m > 0) pair::eval_pair_batch(batch, arrays, mi, pp, h, d, dt_spring, isa);
    };
    // Exact skip: backbone points moved at most disp since the build, so the distance is still
    // >= gap0 + d - disp_i - disp_j > d (the margin covers rounding). Same as evaluating it.
    const auto skipped = [&](std::int32_t q, const PairIdx p) {
      return gap0[q] > disp[p.i] + disp[p.j] + kSkipMargin;
    };
    // A block's pairs that the skip keeps (pair, rods).
    std::int32_t cand_q[kBlock + pair::kFilterSlack], cand_i[kBlock + pair::kFilterSlack],
        cand_j[kBlock + pair::kFilterSlack];
    const pair::Candidates cand{cand_q, cand_i, cand_j};
#pragma omp for schedule(static)
    for (std::int64_t blk = 0; blk < nblocks; ++blk) {
      const std::int32_t q0 = static_cast<std::int32_t>(blk * kBlock);
      const std::int32_t q1 = static_cast<std::int32_t>(std::min(ns, (blk + 1) * kBlock));
      if (h == 0.0) {
        // Spheres: the skip (pair::skip_filter) and the reach test each reject about half of the
        // pairs in no predictable order, so both are compactions without a branch on the
        // outcome (only the rare reject of a pair in contact branches): 1.07-1.14x.
        const int nc = pair::skip_filter(arrays, pij, gap0, disp, kSkipMargin, q0, q1, cand, isa);
        for (int c = 0; c < nc;) {
          c = pair::stage_in_reach(batch, arrays, cand, c, nc, mi, h, d, isa);
          if (c < nc) flush();  // the batch has no room for a whole group
        }
      } else if (isa != pair::BatchIsa::kBaseline) {
        // Rods, with the skip four (AVX2) or eight (AVX-512) pairs at a time: 1.1-1.2x against
        // the branch per pair below. The kernel applies the reach test itself (it almost never
        // rejects a rod pair).
        const int nc = pair::skip_filter(arrays, pij, gap0, disp, kSkipMargin, q0, q1, cand, isa);
        for (int c = 0; c < nc; ++c) {
          const std::int32_t q = cand_q[c], j = cand_j[c];
          batch.push(q, cand_i[c], j);
          pair::prefetch_entries(gout, epos, q);
          __builtin_prefetch(&kin[j]);
          __builtin_prefetch(reinterpret_cast<const char*>(&kin[j]) + 64);
          if (batch.full()) flush();
        }
      } else {
        // Rods on the baseline build: a branch per pair (the scalar compaction lost 3-4 % here:
        // rods' skips come in runs, which the branch predicts).
        for (std::int32_t q = q0; q < q1; ++q) {
          const PairIdx p = pij[q];
          if (skipped(q, p)) {
            pair::open_pair(arrays, q);
            continue;
          }
          batch.push(q, p.i, p.j);
          pair::prefetch_entries(gout, epos, q);
          __builtin_prefetch(&kin[p.j]);  // the partner's record, which the kernel reads
          __builtin_prefetch(reinterpret_cast<const char*>(&kin[p.j]) + 64);
          if (batch.full()) flush();
        }
      }
      flush();
    }
    const double my_worst = batch.worst;
#pragma omp critical(rodpile_worst_overlap)
    worst = std::max(worst, my_worst);  // max: the same whatever the order
#pragma omp master
    timer.lap(perf::kPairs);

#pragma omp for schedule(static) reduction(min : bad)
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t i = static_cast<std::size_t>(perm[k]);
      Vec3 f = weight, t{};
      // Every entry, without a test: the entries of pairs not in contact hold exact zeros, and
      // x + 0 == x, so the sum is the contacts' sum (up to the sign of an exactly zero total).
      for (std::int32_t e = pl_.csr_off[k]; e < pl_.csr_off[k + 1]; ++e) {
        f += gout[e].f;
        t += gout[e].t;
      }
      const RodKin& r = kin[k];
      for (std::size_t w = 0; w < nwall; ++w) {
        const WallNow& wn = wnow[w];
        WallSlot* const ws = wslot + k * wstride + wn.off;
        for (int c = 0; c < nsites; ++c) {
          // The centre from the rod record: in_.pos[k]'s value, already at hand.
          WallSlot& fs = ws[c];
          const Vec3 site = cap_centre(r.x, h, c, r.u);
          WallGap g;
          if (wn.level) {
            g.gap = site.z - wn.z0;
            g.touching = g.gap < radius;
          } else {
            g = wall_gap(walls[w], wn.shift, site, radius);
          }
          if (!g.touching) {
            if (fs.active) fs = WallSlot{};  // an inactive slot is already the empty one
            continue;
          }
          if (wn.level) g.n = Vec3{0, 0, 1};
          const WallEval e = wall_contact(walls[w], g, wn.vel, radius, r.x, site, r.v, r.w, fs.xi, dt_spring);
          record_wall_contact(fs, e);
          f += e.f;
          t += e.t;
        }
        if (wn.extra == 0) continue;
        // A plate's edges or a cone's rims against the backbone (physics/wall.hpp, wall_site).
        const bool near = norm2(r.x - wn.centre) <= wn.reach2;
        // A rim only within the rod's vertical reach (|z - z_rim| < h |u_z| + d/2, with a margin
        // far above the rounding of cone_rim_site's own test): most rods skip both its sites here.
        const double reach_z = h * std::fabs(r.u.z) + radius + 1e-6;
        for (int c = kCapSites; c < kCapSites + wn.extra; ++c) {
          WallSlot& fs = ws[c];
          const bool try_site =
              near && (!wn.rims || std::fabs(r.x.z - wn.rim_z[(c - kCapSites) >> 1]) < reach_z);
          const WallSite es = try_site ? wall_site(walls[w], wn.shift, r.x, r.u, h, radius, c) : WallSite{};
          if (!es.g.touching) {
            if (fs.active) fs = WallSlot{};
            continue;
          }
          const WallEval e =
              wall_contact(walls[w], es.g, wn.vel, radius, r.x, es.site, r.v, r.w, fs.xi, dt_spring);
          record_wall_contact(fs, e);
          f += e.f;
          t += e.t;
        }
      }
      fk_[k] = f;
      tk_[k] = t;
      if (step != nullptr) {  // the closing kick, and the test for non-finite values
        in_.vel[k] += (step->hdt * step->inv_m) * f;
        in_.angmom[k] += step->hdt * t;
        if (!isfinite(in_.pos[k]) || !isfinite(in_.vel[k]) || !isfinite(in_.angmom[k]) || !isfinite(f))
          bad = std::min(bad, static_cast<std::int64_t>(i));
      }
    }
  }
  out_stale_ = true;
  max_overlap_ = worst;
  timer.lap(perf::kGather);
  forces_valid_ = true;
  return bad == std::numeric_limits<std::int64_t>::max() ? -1 : bad;
}

void Simulation::recompute_forces() {
  // Evaluate with copies of the springs so nothing is advanced (the list is rebuilt first, so the
  // copies line up with the pairs evaluated).
  ensure_neighbors();
  ContactStore before;
  before.copy_from(store_);
  compute_forces(0.0);
  store_.keep_springs(before);
}

void Simulation::reset_slip() { store_.reset_slip(); }

void Simulation::check_health(std::int64_t bad) {
  if (bad >= 0) {
    std::ostringstream m;
    m << "run blew up at step " << st_.step << " (t = " << st_.time << "): rod id " << st_.id[bad]
      << " has a non-finite position, velocity or force. Advice: reduce integration.dt, check the contact"
         " parameters (large damping needs a smaller dt) and the initial overlaps (run a minimize stage "
         "first).";
    restore_backup(m.str());
  }
  if (!opt_.check_overlap || !(max_overlap_ > opt_.max_overlap)) return;
  // Name the first pair (in pair order) with the largest overlap.
  std::int32_t wq = -1;
  pl_.visit_in_order([&](std::int32_t q) {
    if (wq < 0 && store_.pact[q] && store_.pdat[q].overlap == max_overlap_) wq = q;
  });
  std::ostringstream m;
  m << "run blew up at step " << st_.step << " (t = " << st_.time << "): overlap " << max_overlap_ << " d";
  if (wq >= 0) m << " between rods " << st_.id[pl_.state_i(wq)] << " and " << st_.id[pl_.state_j(wq)];
  m << " exceeds the limit " << opt_.max_overlap
    << " d. Advice: reduce integration.dt, lower gravity or velocities, or remove initial overlaps with a"
       " minimize/prepare stage.";
  restore_backup(m.str());
}

void Simulation::restore_backup(const std::string& why) {
  std::string msg = why;
  if (backup_.valid) {
    st_ = backup_.st;
    pl_ = backup_.pl;
    store_ = backup_.store;
    force_ = backup_.force;
    torque_ = backup_.torque;
    out_stale_ = false;
    in_stale_ = true;
    nbr_.invalidate();  // the next step rebuilds and re-matches the restored springs
    msg += " The state was reset to the last good backup at step " + std::to_string(st_.step) + ".";
  }
  throw BlowUpError(msg);
}

void Simulation::run(std::int64_t nsteps) {
  if (!forces_valid_) compute_forces(0.0);
  sync_in();
  const double dt = opt_.dt;
  const double hdt = 0.5 * dt;
  const Integrate integrate{dt, hdt, 1.0 / st_.shape.mass, 1.0 / st_.shape.inertia_perp,
                            1.0 / st_.shape.inertia_axial - 1.0 / st_.shape.inertia_perp};
  for (std::int64_t s = 0; s < nsteps; ++s) {
    StageLap timer;
    if (opt_.backup_interval > 0 && st_.step % opt_.backup_interval == 0) {
      sync_out();
      backup_.st = st_;
      backup_.pl.copy_from(pl_);
      backup_.store.copy_from(store_);
      backup_.force = force_;
      backup_.torque = torque_;
      backup_.valid = true;
    }
    timer.lap(perf::kBackup);
    // Kick, drift, forces, kick: each rod's halves in the passes that visit it anyway, in the
    // internal order (the same bits in any order). Timed as the force loop's stages.
    const std::int64_t bad = compute_forces(dt, &integrate);
    timer = StageLap{};
    st_.step += 1;
    st_.time += dt;
    check_health(bad);
    timer.lap(perf::kHealth);
  }
}

void Simulation::open_axis(int k) {
  if (k < 0 || k > 2) throw InputError("open_axis: axis must be 0, 1 or 2");
  if (!st_.box.periodic[k]) return;
  sync_out();
  in_stale_ = true;
  st_.box.periodic[k] = false;
  for (std::size_t i = 0; i < st_.size(); ++i) st_.image[i][k] = 0;  // the wrapped column is the reference
  nbr_.invalidate();
  forces_valid_ = false;
  // The springs of contacts that only existed through the removed periodic image are dropped by the
  // next evaluation; the others survive because slots are re-matched by rod pair.
}

Thermo Simulation::thermo() const {
  sync_out();
  Thermo t;
  t.step = st_.step;
  t.time = st_.time;
  t.ke_trans = st_.kinetic_translational();
  t.ke_rot = st_.kinetic_rotational();
  std::int64_t sliding = 0, spring_cap = 0, opening = 0;
  pl_.visit_in_order([&](std::int32_t q) {
    const std::uint8_t bits = store_.pact[q];
    if (!bits) return;
    const PairData& s = store_.pdat[q];
    ++t.contacts;
    if (bits & pair::kSliding) ++sliding;
    if (bits & pair::kSpringCap) ++spring_cap;
    if (bits & pair::kOpening) ++opening;
    t.max_overlap = std::max(t.max_overlap, s.overlap);
    t.elastic += contact_energy(ff_.pair, s.overlap, s.xi);
  });
  // Walls in state order: the sums do not depend on the layout. Their loads from the forces
  // re-evaluated at this state with the stored springs (as contacts()).
  t.walls.resize(walls_.size());
  for (std::size_t w = 0; w < walls_.size(); ++w) {
    t.walls[w].id = walls_[w].id;
    t.walls[w].name = walls_[w].name;
  }
  visit_wall_contacts([&](std::size_t, std::size_t w, int, const WallSlot& f, const WallEval& e, double) {
    Thermo::WallLoad& load = t.walls[w];
    if (walls_[w].id == 0) ++t.floor_contacts;
    ++load.contacts;
    t.elastic += contact_energy(walls_[w].law, f.overlap, f.xi);
    if (e.touching) load.force -= e.f;
  });
  const auto frac = [&](std::int64_t k) {
    return t.contacts > 0 ? static_cast<double>(k) / static_cast<double>(t.contacts) : 0.0;
  };
  t.sliding_fraction = frac(sliding);
  t.spring_cap_fraction = frac(spring_cap);
  t.opening_fraction = frac(opening);
  for (std::size_t i = 0; i < st_.size(); ++i) {
    t.max_speed = std::max(t.max_speed, norm(st_.vel[i]));
    t.potential_grav -= st_.shape.mass * dot(ff_.gravity, st_.unwrapped(i));
  }
  return t;
}

ContactList Simulation::contacts() const {
  sync_out();
  ContactList out;
  pl_.visit_in_order([&](std::int32_t q) {
    const std::uint8_t bits = store_.pact[q];
    if (!bits) return;
    const PairData& s = store_.pdat[q];
    const std::int32_t si = pl_.state_i(q), sj = pl_.state_j(q);
    Vec3 xi = s.xi;
    const PairEval e = eval_pair(st_, ff_.pair, si, sj, xi, 0.0);
    if (!e.touching) return;
    ContactRecord r;
    r.id_i = st_.id[si];
    r.id_j = st_.id[sj];
    r.point = e.point;
    r.normal = e.n;
    r.overlap = e.overlap;
    r.s_i = e.si;
    r.s_j = e.sj;
    r.fn = e.cf.fn;
    r.ft = e.cf.ft;
    r.xi = s.xi;
    r.sliding = (bits & pair::kSliding) != 0;
    r.spring_cap = (bits & pair::kSpringCap) != 0;
    r.opening = (bits & pair::kOpening) != 0;
    r.slip = store_.pslip[q];
    const double h = st_.shape.half_length();
    r.end_i = at_backbone_end(e.si, h);
    r.end_j = at_backbone_end(e.sj, h);
    out.push_back(r);
  });
  visit_wall_contacts(
      [&](std::size_t i, std::size_t w, int c, const WallSlot& fs, const WallEval& e, double s) {
        if (!e.touching) return;
        ContactRecord r;
        r.id_i = st_.id[i];
        r.id_j = wall_contact_id(walls_[w].id);
        r.cap = c;
        r.point = e.point;
        r.normal = e.n;
        r.overlap = e.overlap;
        r.s_i = s;
        r.fn = e.cf.fn;
        r.ft = e.cf.ft;
        r.xi = fs.xi;
        r.sliding = fs.sliding;
        r.spring_cap = fs.spring_cap;
        r.opening = fs.opening;
        r.slip = fs.slip;
        // A cap; a plate's edge touches the backbone between its ends, a rim there or at an end.
        r.end_i = c < kCapSites || at_backbone_end(s, st_.shape.half_length());
        out.push_back(r);
      });
  return out;
}

CheckpointData Simulation::checkpoint() const {
  sync_out();
  CheckpointData c;
  c.state = st_;
  c.force = force_;
  c.torque = torque_;
  store_.save(pl_, st_.id, walls_, c);
  return c;
}

void Simulation::restore(const CheckpointData& c) {
  out_stale_ = false;  // everything in_ held is replaced
  in_stale_ = true;
  st_ = c.state;
  validate();
  if (c.force.size() != st_.size() || c.torque.size() != st_.size())
    throw InputError("checkpoint forces do not match the number of rods");
  store_.reset(st_.size(), wall_sites_of(walls_));
  force_ = c.force;
  torque_ = c.torque;
  pl_.pij.clear();
  nbr_.invalidate();
  ensure_neighbors();
  const ContactStore::SavedBits bits = store_.load(c, pl_, st_.id, walls_);
  // Refresh overlap/active bookkeeping without touching springs or the saved forces, then put
  // back the checkpointed evaluation's state bits.
  const auto f = force_;
  const auto t = torque_;
  recompute_forces();
  store_.apply(bits);
  sync_out();
  force_ = f;
  torque_ = t;
  in_stale_ = true;  // the saved forces go back into fk_, tk_
  forces_valid_ = true;
}

}  // namespace rodpile
