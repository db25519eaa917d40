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

/// One contact site of a rod against one wall (physics/wall.hpp, wall_site: an end cap, or the
/// backbone at a plate's edge).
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
  // One slot per rod, wall and site (wall_sites: the two caps at -l/2, +l/2, one used for
  // spheres; a plate's four edges), internal order, rod-major (wall_index), so that the gather
  // streams through them.
  std::vector<WallSlot> wslot;

  /// The wall slots' layout: sites[w] slots for wall w (wall_sites of each wall in force).
  using Sites = std::vector<int>;
  std::size_t walls() const { return off_.empty() ? 0 : off_.size() - 1; }
  int sites(std::size_t w) const { return static_cast<int>(off_[w + 1] - off_[w]); }
  /// Slots per rod (all walls).
  std::size_t stride() const { return off_.empty() ? 0 : off_.back(); }
  /// The first slot of wall w within a rod's.
  std::size_t offset(std::size_t w) const { return off_[w]; }
  std::size_t wall_index(std::size_t k, std::size_t w, int site) const {
    return k * stride() + off_[w] + static_cast<std::size_t>(site);
  }
  /// Whether the wall slots are laid out for n rods and these sites.
  bool fits(std::size_t n, const Sites& sites) const;

  /// Nothing in contact: no pair histories (the next relayout sizes them), empty wall slots for
  /// n rods and these sites.
  void reset(std::size_t n, const Sites& sites);
  /// No pair histories (the next relayout sizes them); the wall slots stay.
  void clear_pairs();
  /// Empty wall slots for n rods and these sites; the pair histories stay.
  void reset_walls(std::size_t n, const Sites& sites);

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

  /// The walls changed from old_ids to new_ids (wall order), with new_sites: a slot stays with
  /// its wall id and site, the slots of new walls are empty, those of removed walls are dropped.
  /// n: the rods.
  void remap_walls(std::size_t n, const std::vector<int>& old_ids, const std::vector<int>& new_ids,
                   const Sites& new_sites);

  /// Start a new slip window: every contact's accumulated slip is set to 0.
  void reset_slip();
  /// Zero springs and slips, pairs and walls (a frictionless evaluation keeps nothing).
  void clear_springs();
  /// After an evaluation that must not advance anything: the contacts still in touch take back
  /// their springs and slips from `before` (a copy made before it, on the same layout).
  void keep_springs(const ContactStore& before);
  /// = o, keeping capacity (the blow-up guard's backup, every backup_interval steps).
  void copy_from(const ContactStore& o);

  /// Calls f(i, w, site, slot) for every wall slot in contact, by wall, then rod in state order,
  /// then site: sums over them do not depend on the internal order.
  template <class F>
  void visit_wall_contacts(const PairLayout& L, F&& f) const {
    const std::size_t n = L.rods();
    for (std::size_t w = 0; w < walls(); ++w)
      for (std::size_t i = 0; i < n; ++i)
        for (int c = 0; c < sites(w); ++c) {
          const WallSlot& s = wslot[wall_index(static_cast<std::size_t>(L.rank[i]), w, c)];
          if (s.active) f(i, w, c, s);
        }
  }

  /// The histories in contact, keyed by rod id (ids: by state index) and wall id, into
  /// c.pair_history (in the pairs' state order) and c.floor_history (by wall, rod, site).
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
  /// in the list, or a site the wall does not have.
  SavedBits load(const CheckpointData& c, const PairLayout& L, const std::vector<std::int64_t>& ids,
                 const std::vector<Wall>& walls);
  void apply(const SavedBits& b);

 private:
  std::vector<std::size_t> off_;  // wall w's slots are off_[w] .. off_[w + 1] - 1 of each rod's
  void lay_out(const Sites& sites);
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
