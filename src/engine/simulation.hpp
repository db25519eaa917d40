#pragma once
// The engine: forces (rod-rod, floor, gravity), velocity-Verlet integration with exact free
// rotation of the axisymmetric rods, contact histories, boundaries. One class wires the pure
// laws (physics/), the geometry (geometry/) and the neighbour list (neighbor/) together.
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/checkpoint_data.hpp"
#include "core/contact_record.hpp"
#include "core/errors.hpp"
#include "core/state.hpp"
#include "engine/contact_store.hpp"
#include "engine/pair_batch.hpp"
#include "engine/pair_layout.hpp"
#include "engine/rod_pass.hpp"
#include "neighbor/neighbor_list.hpp"
#include "physics/contact_law.hpp"
#include "physics/wall.hpp"

namespace rodpile {

/// Which forces act. Units: d = 1, k_n = 1, m = 1.
struct ForceField {
  ContactParams pair;          ///< rod-rod law
  bool floor_enabled = false;  ///< frictional floor at z = floor_z acting on the end caps
  double floor_z = 0.0;        ///< floor height [d]
  ContactParams floor{.cn = 2.0, .ct = 2.0, .mu = 10.0};  ///< paper: mu_W = 10, c = 2
  /// Further walls (physics/wall.hpp), each with an id > 0, unique. The floor is the plane wall
  /// of id 0 at z = floor_z that the engine puts first (Simulation::walls()).
  std::vector<Wall> walls;
  Vec3 gravity{0, 0, 0};  ///< acceleration [d/tau^2], e.g. (0, 0, -1e-3)
  bool operator==(const ForceField& o) const {
    return pair == o.pair && floor_enabled == o.floor_enabled && floor_z == o.floor_z && floor == o.floor &&
           walls == o.walls && gravity.x == o.gravity.x && gravity.y == o.gravity.y &&
           gravity.z == o.gravity.z;
  }
};

/// The wall list a force field describes: the floor (id 0, when enabled), then ff.walls.
std::vector<Wall> walls_of(const ForceField& ff);

struct EngineOptions {
  double dt = 0.01;             ///< time step [tau]
  double skin = 0.4;            ///< Verlet skin [d]
  int threads = 0;              ///< OpenMP threads, 0 = runtime default
  bool allow_large_dt = false;  ///< skip the stability check (expert override)
  bool check_overlap = true;    ///< stop when an overlap exceeds max_overlap (blow-up guard)
  double max_overlap = 0.5;     ///< [d]
  int backup_interval = 200;    ///< steps between in-memory backups restored on blow-up
};

struct Thermo {
  std::int64_t step = 0;
  double time = 0;
  double ke_trans = 0;        ///< sum m v^2 / 2 [k_n d^2]
  double ke_rot = 0;          ///< sum w.L / 2
  double elastic = 0;         ///< springs of all contacts, rod-rod and floor
  double potential_grav = 0;  ///< -sum m g.x (relative to the origin)
  std::int64_t contacts = 0;  ///< rod-rod contacts
  std::int64_t floor_contacts = 0;
  double sliding_fraction = 0;     ///< of rod-rod contacts: at the Coulomb cap (last step)
  double spring_cap_fraction = 0;  ///< of rod-rod contacts: trial spring alone over the cap
  double opening_fraction = 0;     ///< of rod-rod contacts: f_n <= 0
  double max_overlap = 0;          ///< [d]
  double max_speed = 0;            ///< largest |v| [d/tau]
  /// Per wall (Simulation::walls() order): its contacts and the force the rods exert on it.
  struct WallLoad {
    int id = 0;
    std::string name;
    std::int64_t contacts = 0;
    Vec3 force;  ///< minus the sum of the wall's contact forces on the rods [k_n d]
  };
  std::vector<WallLoad> walls;
};

/// FIRE minimiser settings (Bitzek et al., PRL 97, 170201 (2006)); defaults are the paper's values.
/// The minimisation stops at the first of: the largest overlap <= max_overlap (the overlaps are
/// removed), every |F| and |tau| <= force_tol (a local minimum: a jammed state keeps its overlaps),
/// max_steps iterations.
struct MinimizeParams {
  double max_overlap = 1e-3;  ///< overlap criterion [d]; 0 = only when no rods touch
  double force_tol = 1e-6;    ///< force criterion on every |F| [k_n d] and |tau| [k_n d^2]
  std::int64_t max_steps = 200000;
  double dt_start = 0.02;  ///< initial FIRE step [tau]
  double dt_max = 0.2;     ///< largest FIRE step [tau]
  double max_move = 0.1;   ///< largest displacement of any rod tip per step [d]
  int n_min = 5;
  double f_inc = 1.1, f_dec = 0.5, alpha_start = 0.1, f_alpha = 0.99;
};

/// FIRE's own state between two of its iterations: with the rods' positions and orientations,
/// everything a minimisation needs to go on bitwise (what a checkpoint written inside the prepare
/// stage holds; docs/checkpoints.md).
struct FireState {
  std::vector<Vec3> v;     ///< velocities [d/tau]
  std::vector<Vec3> w;     ///< angular velocities [1/tau]
  double dt = 0;           ///< the current FIRE step [tau]
  double alpha = 0;        ///< the current mixing parameter [-]
  int since_negative = 0;  ///< iterations since the power P = F.v was last <= 0
  std::int64_t steps = 0;  ///< iterations done
};

/// Which criterion ended a minimisation.
enum class MinimizeStop { none, overlap, force, steps };

struct MinimizeResult {
  std::int64_t steps = 0;
  bool converged = false;  ///< stopped by the overlap or the force criterion (not the step cap)
  MinimizeStop stop = MinimizeStop::none;
  double energy = 0;       ///< elastic energy at the end [k_n d^2]
  double max_overlap = 0;  ///< [d]
  double max_force = 0;    ///< largest |F| [k_n d]
  double max_torque = 0;   ///< largest |tau| [k_n d^2]
};

/// Largest stable time step of the explicit scheme for these parameters (see docs/model.md):
/// min over contact springs of (2/w)(sqrt(1+z^2) - z), w = sqrt(k/m_eff), z = c/(2 sqrt(k m_eff)),
/// with m_eff the smallest effective mass (rod tip, lever arm l/2).
double stability_limit_dt(const RodShape& shape, const ForceField& ff);

class Simulation {
 public:
  Simulation(State state, ForceField ff, EngineOptions opt);

  /// Advance n steps. Throws BlowUpError (state restored to the last good backup).
  void run(std::int64_t n);
  void step() { run(1); }

  const State& state() const {
    sync_out();
    return st_;
  }
  /// Mutable access; call invalidate() after changing positions or the box. The engine reads
  /// the state back before its next step. Fetch the reference again after any run(),
  /// recompute_forces(), minimize() or restore(): writes through an old one are lost. (The const
  /// accessors bring a cached view up to date: not for concurrent use from several threads.)
  State& mutable_state() {
    sync_out();
    in_stale_ = true;
    return st_;
  }
  void invalidate();

  const ForceField& force_field() const { return ff_; }
  /// The walls in force, floor first (walls_of(force_field())).
  const std::vector<Wall>& walls() const { return walls_; }
  void set_force_field(const ForceField& ff);
  const EngineOptions& options() const { return opt_; }
  double dt() const { return opt_.dt; }

  /// Turn a periodic axis into an open one without moving any rod (image counters folded in;
  /// the rods keep their wrapped positions, so the column stays in one piece).
  void open_axis(int k);

  /// Forces and torques of the last evaluation (state order).
  const std::vector<Vec3>& forces() const {
    sync_out();
    return force_;
  }
  const std::vector<Vec3>& torques() const {
    sync_out();
    return torque_;
  }

  Thermo thermo() const;
  /// Contacts at the current state (forces re-evaluated with the stored springs, not advanced).
  ContactList contacts() const;

  const NeighborList& neighbors() const { return nbr_; }

  /// Histories and the forces needed to continue bitwise identically.
  CheckpointData checkpoint() const;
  /// Restore from a checkpoint (state, forces, histories). Stage bookkeeping is the caller's.
  void restore(const CheckpointData& c);

  /// Frictionless energy minimisation of positions AND orientations with FIRE: no gravity, no
  /// floor, no damping, no tangential springs (the force field is restored afterwards, histories
  /// and velocities are cleared). The callback, if set, is called every 1000 steps.
  /// `from`: go on from a FireState that `at_boundary` reported for the state now held (the
  /// result is bitwise that of the minimisation it was taken from). `at_boundary`, if set, is
  /// called before every iteration with FIRE's state (for checkpoints; it may throw to stop, and
  /// the simulation is then left mid-minimisation: restore or rebuild it before reuse).
  MinimizeResult minimize(const MinimizeParams& p,
                          const std::function<void(const MinimizeResult&)>& progress = {},
                          const FireState* from = nullptr,
                          const std::function<void(const FireState&)>& at_boundary = {});

  /// Re-evaluate forces at the current state without advancing springs (e.g. after editing).
  void recompute_forces();

  /// Start a new slip window: every contact's accumulated slip (ContactRecord::slip) is set to 0.
  /// Slip then accumulates, step by step, the length the Coulomb cap removes from each trial
  /// spring (ContactForce::slip), until the next reset or until the contact opens.
  void reset_slip();

 private:
  // A listed pair by internal index (see pl_.perm), its spring and overlap (read only while in
  // contact: pl_.pact), and one of its two gather entries (engine/pair_batch.hpp).
  using PairIdx = pair::PairIdx;
  using PairData = pair::PairData;
  using GatherEntry = pair::GatherEntry;

  void validate() const;
  void ensure_neighbors();
  void relayout();  // lay the pair arrays out for the list just built
  /// One velocity-Verlet step's per-rod halves (see run()).
  using Integrate = rodpass::Drift;
  /// Forces at the current state, springs advanced by dt_spring. With step, also the step's
  /// opening kick and drift (fused into the rod-record pass, before the forces) and its closing
  /// kick (fused into the gather); returns the first rod (state index) whose position, velocity,
  /// angular momentum or force is then not finite, or -1.
  std::int64_t compute_forces(double dt_spring, const Integrate* step = nullptr);
  void wrap_positions();
  void check_health(std::int64_t bad_rod);
  void restore_backup(const std::string& why);
  /// Calls f(i, w, site, slot, e, s) for every wall slot in contact (ContactStore::
  /// visit_wall_contacts' order: sums over them do not depend on the layout), e its contact
  /// re-evaluated at the current state with the stored spring (not advanced), s where on the
  /// backbone it sits [d]. Used by thermo() and contacts().
  template <class F>
  void visit_wall_contacts(F&& f) const;
  /// walls_ from ff_, the wall histories kept by wall id.
  void update_walls();
  /// Bring st_, force_ and torque_ (state order) up to date with in_, fk_ and tk_.
  void sync_out() const;
  /// Read st_, force_ and torque_ back into the internal order after a caller changed them.
  void sync_in();

  // st_ is the state in the callers' order (rod i is slot i, as loaded), force_ and torque_
  // with it. During a run the engine works on its own copy in the internal order below, and
  // st_ is a view of it brought up to date on demand (sync_out), hence mutable.
  mutable State st_;
  ForceField ff_;
  EngineOptions opt_;
  NeighborList nbr_;
  // Internal order: rod data of the force loop are held in the neighbour list's Morton order, so a
  // pair's two rods are near each other in memory. Forces, histories and outputs do not depend on
  // it (summation in pair order). The layout and the histories laid out with it are made at a
  // list rebuild, kept (and backed up) together.
  PairLayout pl_;
  ContactStore store_;              // the contact histories (pairs of pl_, and every cap against walls_)
  std::vector<Wall> walls_;         // walls_of(ff_)
  double max_overlap_ = 0;          // largest overlap of the last evaluation [d]
  std::int64_t layout_build_ = -1;  // the list build the pair arrays were laid out for
  // Pair skipping: gap0_[q] is pair q's backbone distance minus d at the last list build, ref_x_ and
  // ref_u_ the centres and axes then (internal order), disp_ each rod's largest displacement of
  // any backbone point since (backbone_displacement). A pair with gap0 > disp_i + disp_j cannot
  // touch: not evaluated.
  std::vector<double> gap0_;
  std::vector<Vec3> ref_x_, ref_u_;
  std::vector<double> disp_;
  // Gather entries, one per CSR entry (so the gather streams): the pair loop writes a contact's
  // force and torques into the entries of both rods (epos_[q]: their positions) and zeroes them
  // when the contact opens. Rebuilt at every relayout, so not part of the backup.
  std::vector<PairIdx> epos_;
  std::vector<GatherEntry> gout_;
  struct LayoutScratch {  // relayout's work arrays, kept so rebuilds do not reallocate
    std::vector<std::int32_t> start, at, slot_of, fill;
    std::vector<PairIdx> pij;
    std::vector<std::int32_t> old_rank;
  } lay_;
  mutable std::vector<Vec3> force_, torque_;
  // The dynamic state in the internal order: in_.pos[k] is rod pl_.perm[k]'s centre, fk_[k] its
  // force. Every per-rod pass of a step (kicks, drift, rod records, gather) then streams through
  // the same order as the force loop's rod data, and with a static schedule each thread keeps
  // the same rods in every pass (before, the kicks ran in state order and the rod-record pass and
  // the gather read and wrote random state slots, half of them in the other core's cache).
  // Only pos, quat, vel, angmom, image, box and shape of in_ are used.
  State in_;
  std::vector<Vec3> fk_, tk_;
  mutable bool out_stale_ = false;  // in_ is ahead of st_ (sync_out copies)
  bool in_stale_ = true;            // st_ is ahead of in_ (sync_in copies); never both
  bool forces_valid_ = false;

  struct Backup {
    State st;
    PairLayout pl;
    ContactStore store;
    std::vector<Vec3> force, torque;
    bool valid = false;
  } backup_;
};

}  // namespace rodpile
