#pragma once
// The contact histories: what a contact remembers from one step to the next (its tangential
// spring, overlap, state bits and accumulated slip), for every rod-rod pair of the neighbour list
// and every end cap against every wall. The force loop reads and writes them in place, laid out
// as the engine's pairs and rods are (engine/pair_layout.hpp); wherever they cross a boundary
// they are keyed by rod ids and wall ids instead: a list rebuild or reordering carries each
// pair's history to the same two rods, a change of walls keeps each cap's by wall id, and a
// checkpoint writes and reads them by rod id and wall id.
//
// A new history (a rolling spring, say) is a field here: the force loop updates it, and the
// carrying over, backups and checkpoints are this unit's.
#include <cstdint>
#include <utility>
#include <vector>

#include "core/checkpoint_data.hpp"
#include "engine/pair_batch.hpp"
#include "engine/pair_layout.hpp"
#include "physics/wall.hpp"

namespace rodpile {

/// One end cap's contact with one wall.
struct WallSlot {
  Vec3 xi;              ///< tangential spring [d]
  double overlap = 0;   ///< [d]
  double slip = 0;      ///< accumulated while in contact since the last reset_slip() [d]
  bool active = false;  ///< in contact at the last evaluation
  bool sliding = false;
  bool spring_cap = false;
  bool opening = false;
};

class ContactStore {
 public:
  // Pair q of the layout: state bits (pair::kInContact | pair::kSliding ..., 0 while apart),
  // spring and overlap (read only while in contact), slip since it touched or the last
  // reset_slip() [d].
  std::vector<std::uint8_t> pact;
  std::vector<pair::PairData> pdat;
  std::vector<double> pslip;
  // 2 slots per rod and wall (caps at -l/2, +l/2; one used for spheres), internal order,
  // rod-major (wall_index), so that the gather streams through them.
  std::vector<WallSlot> wslot;

  std::size_t walls() const { return nwall_; }
  std::size_t wall_index(std::size_t k, std::size_t w, int cap) const {
    return (k * nwall_ + w) * 2 + static_cast<std::size_t>(cap);
  }
  /// Whether the wall slots are laid out for n rods and nw walls.
  bool fits(std::size_t n, std::size_t nw) const { return nwall_ == nw && wslot.size() == 2 * n * nw; }

  /// Nothing in contact: no pair histories (the next relayout sizes them), n rods x nw walls of
  /// empty slots.
  void reset(std::size_t n, std::size_t nw);
  /// No pair histories (the next relayout sizes them); the wall slots stay.
  void clear_pairs();
  /// n rods x nw walls of empty wall slots; the pair histories stay.
  void reset_walls(std::size_t n, std::size_t nw);

  /// The three parts of carrying the histories over to a new layout (Simulation::relayout):
  /// 1. before the layout changes, remember the pairs in contact by their rods' state indices
  ///    (none when the histories are not laid out for `old`);
  void begin_relayout(const PairLayout& old);
  /// 2. the wall slots follow their rods from the old internal order (old_rank: state index ->
  ///    old internal rod; empty or of another size: no old order, all slots empty) to the new
  ///    one (perm: new internal rod -> state index);
  void follow_rods(const std::vector<std::int32_t>& old_rank, const std::vector<std::int32_t>& perm);
  /// 3. pair p of the new list (state indices, sorted by (i, j)) at layout slot slot_of[p] takes
  ///    the history of the same two rods, if they were in contact; every other pair is apart.
  void carry_pairs(const std::vector<std::pair<std::int32_t, std::int32_t>>& pairs,
                   const std::vector<std::int32_t>& slot_of);

  /// The walls changed from old_ids to new_ids (wall order): a slot stays with its wall id, the
  /// slots of new walls are empty, those of removed walls are dropped. n: the rods.
  void remap_walls(std::size_t n, const std::vector<int>& old_ids, const std::vector<int>& new_ids);

  /// Start a new slip window: every contact's accumulated slip is set to 0.
  void reset_slip();
  /// Zero springs and slips, pairs and walls (a frictionless evaluation keeps nothing).
  void clear_springs();
  /// After an evaluation that must not advance anything: the contacts still in touch take back
  /// their springs and slips from `before` (a copy made before it, on the same layout).
  void keep_springs(const ContactStore& before);
  /// = o, keeping capacity (the blow-up guard's backup, every backup_interval steps).
  void copy_from(const ContactStore& o);

  /// Calls f(i, w, cap, slot) for every wall slot in contact, by wall, then rod in state order,
  /// then cap: sums over them do not depend on the internal order.
  template <class F>
  void visit_wall_contacts(const PairLayout& L, F&& f) const {
    const std::size_t n = L.rods();
    for (std::size_t w = 0; w < nwall_; ++w)
      for (std::size_t i = 0; i < n; ++i)
        for (int cap = 0; cap < 2; ++cap) {
          const WallSlot& s = wslot[wall_index(static_cast<std::size_t>(L.rank[i]), w, cap)];
          if (s.active) f(i, w, cap, s);
        }
  }

  /// The histories in contact, keyed by rod id (ids: by state index) and wall id, into
  /// c.pair_history (in the pairs' state order) and c.floor_history (by wall, rod, cap).
  void save(const PairLayout& L, const std::vector<std::int64_t>& ids, const std::vector<Wall>& walls,
            CheckpointData& c) const;

  /// What load() read of the state bits of the checkpointed evaluation: they replace those of
  /// the re-evaluation that follows a restore (which sees the springs after the step, and a
  /// spring left at the cap reads as below it), so outputs redone at that step equal the first.
  struct SavedBits {
    std::vector<std::pair<std::size_t, std::uint8_t>> pairs;  ///< (pair slot, bits)
    std::vector<std::pair<std::size_t, std::uint8_t>> walls;  ///< (wall slot, FloorHistory::flags)
  };
  /// Read c's histories into this store, freshly reset and laid out (L) for c's state. Contacts
  /// with a wall not in `walls` are dropped (a checkpoint at a stage boundary holds those of a
  /// wall the next stage removes). Throws InputError for an unknown rod id, a pair that is not
  /// in the list, or an invalid cap.
  SavedBits load(const CheckpointData& c, const PairLayout& L, const std::vector<std::int64_t>& ids,
                 const std::vector<Wall>& walls);
  void apply(const SavedBits& b);

 private:
  std::size_t nwall_ = 0;
  struct Open {  // a pair in contact before a relayout: its rods' state indices and slot
    std::int32_t a, b, q;
  };
  std::vector<Open> open_;
  // Scratch of the relayout (kept, so rebuilds do not reallocate).
  std::vector<std::uint8_t> pact_new_;
  std::vector<pair::PairData> pdat_new_;
  std::vector<double> pslip_new_;
  std::vector<WallSlot> wslot_new_;
};

}  // namespace rodpile
