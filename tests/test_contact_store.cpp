// The contact store (engine/contact_store.hpp) on its own: histories follow their rods' ids and
// their walls' ids through relayouts, reorderings, wall changes and checkpoints. Each case builds
// the layouts by hand, so the expected slot of every history is known exactly.
#include <gtest/gtest.h>

#include <algorithm>

#include "core/errors.hpp"
#include "engine/contact_store.hpp"

using namespace rodpile;

namespace {

using StatePairs = std::vector<std::pair<std::int32_t, std::int32_t>>;

/// A layout for internal order perm with the given state pairs (sorted by (i, j)) in slots
/// slot_of[p]. The gather lists are made as the engine makes them (entries in pair order).
PairLayout layout(const std::vector<std::int32_t>& perm, const StatePairs& pairs,
                  const std::vector<std::int32_t>& slot_of) {
  PairLayout L;
  const std::size_t n = perm.size(), np = pairs.size();
  L.perm = perm;
  L.rank.assign(n, 0);
  for (std::size_t k = 0; k < n; ++k) L.rank[perm[k]] = static_cast<std::int32_t>(k);
  L.pij.resize(np);
  for (std::size_t p = 0; p < np; ++p) L.pij[slot_of[p]] = {L.rank[pairs[p].first], L.rank[pairs[p].second]};
  L.csr_off.assign(n + 1, 0);
  for (const auto& pr : pairs) {
    ++L.csr_off[L.rank[pr.first] + 1];
    ++L.csr_off[L.rank[pr.second] + 1];
  }
  for (std::size_t k = 0; k < n; ++k) L.csr_off[k + 1] += L.csr_off[k];
  L.csr.resize(static_cast<std::size_t>(L.csr_off[n]));
  std::vector<std::int32_t> fill(L.csr_off.begin(), L.csr_off.end() - 1);
  for (std::size_t p = 0; p < np; ++p) {
    L.csr[fill[L.rank[pairs[p].first]]++] = 2 * slot_of[p];
    L.csr[fill[L.rank[pairs[p].second]]++] = 2 * slot_of[p] + 1;
  }
  return L;
}

/// A store laid out for L with nw walls, nothing in contact.
ContactStore empty_store(const PairLayout& L, std::size_t nw) {
  ContactStore s;
  s.reset(L.rods(), ContactStore::Sites(nw, 2));
  s.pact.assign(L.pairs(), 0);
  s.pdat.assign(L.pairs(), pair::PairData{});
  s.pslip.assign(L.pairs(), 0.0);
  return s;
}

/// The slot of the pair of state indices (a, b) in L, or -1.
int slot_of_pair(const PairLayout& L, std::int32_t a, std::int32_t b) {
  for (std::size_t q = 0; q < L.pairs(); ++q)
    if (L.state_i(static_cast<std::int32_t>(q)) == a && L.state_j(static_cast<std::int32_t>(q)) == b)
      return static_cast<int>(q);
  return -1;
}

Wall wall_with_id(int id) {
  Wall w;
  w.id = id;
  w.name = "wall ";  // (not "wall " + to_string: GCC 12 warns falsely on that, -Wrestrict)
  w.name += std::to_string(id);
  return w;
}

}  // namespace

TEST(ContactStore, RelayoutCarriesEachHistoryToTheSameTwoRods) {
  // Four rods; old list {01, 02, 13, 23} in the identity order, 01 and 13 in contact. The new list
  // {01, 03, 13} in the order (3, 1, 0, 2) with shuffled slots: 01 and 13 keep their springs, slips
  // and bits; 03 (new) is apart; 02 and 23 (gone) are dropped.
  const StatePairs old_pairs{{0, 1}, {0, 2}, {1, 3}, {2, 3}};
  const PairLayout old = layout({0, 1, 2, 3}, old_pairs, {0, 1, 2, 3});
  ContactStore s = empty_store(old, 1);
  s.pact[0] = pair::kInContact | pair::kSliding;
  s.pdat[0] = {Vec3{0.1, 0.2, 0.3}, 0.01};
  s.pslip[0] = 0.5;
  s.pact[2] = pair::kInContact;
  s.pdat[2] = {Vec3{-1, 0, 2}, 0.02};
  s.pslip[2] = 0.25;
  s.pact[3] = 0;  // apart: its (zero) record must not travel
  // The wall slots of rods 1 and 3 (internal = state here).
  s.wslot[s.wall_index(1, 0, 1)] = {Vec3{7, 0, 0}, 0.03, 1.5, true, true, false, false};
  s.wslot[s.wall_index(3, 0, 0)] = {Vec3{0, 8, 0}, 0.04, 2.5, true, false, true, false};

  const std::vector<std::int32_t> perm{3, 1, 0, 2};
  const StatePairs new_pairs{{0, 1}, {0, 3}, {1, 3}};
  const std::vector<std::int32_t> new_slot{2, 0, 1};
  s.begin_relayout(old);
  s.follow_rods(old.rank, perm);
  s.carry_pairs(new_pairs, new_slot);
  const PairLayout now = layout(perm, new_pairs, new_slot);

  ASSERT_EQ(s.pact.size(), 3u);
  const int q01 = slot_of_pair(now, 0, 1), q03 = slot_of_pair(now, 0, 3), q13 = slot_of_pair(now, 1, 3);
  EXPECT_EQ(q01, 2);
  EXPECT_EQ(s.pact[q01], pair::kInContact | pair::kSliding);
  EXPECT_EQ(s.pdat[q01].xi.y, 0.2);
  EXPECT_EQ(s.pdat[q01].overlap, 0.01);
  EXPECT_EQ(s.pslip[q01], 0.5);
  EXPECT_EQ(s.pact[q13], pair::kInContact);
  EXPECT_EQ(s.pdat[q13].xi.z, 2.0);
  EXPECT_EQ(s.pslip[q13], 0.25);
  EXPECT_EQ(s.pact[q03], 0);
  EXPECT_EQ(s.pslip[q03], 0.0);
  EXPECT_EQ(s.pdat[q03].xi.x, 0.0);
  // Rod 1 is internal rod 1 again, rod 3 is now internal rod 0.
  EXPECT_EQ(s.wslot[s.wall_index(1, 0, 1)].xi.x, 7.0);
  EXPECT_TRUE(s.wslot[s.wall_index(1, 0, 1)].sliding);
  EXPECT_EQ(s.wslot[s.wall_index(0, 0, 0)].xi.y, 8.0);
  EXPECT_EQ(s.wslot[s.wall_index(0, 0, 0)].slip, 2.5);
  EXPECT_FALSE(s.wslot[s.wall_index(3, 0, 0)].active);  // rod 2 now, never in contact
}

TEST(ContactStore, HistoriesNotLaidOutForTheOldListAreNotCarried) {
  // After reset (a new rod count) the pairs have no histories: a relayout starts apart.
  const PairLayout old = layout({0, 1, 2}, {{0, 1}}, {0});
  ContactStore s;
  s.reset(3, {});
  s.begin_relayout(old);
  s.follow_rods(old.rank, {2, 1, 0});
  s.carry_pairs({{0, 1}, {1, 2}}, {0, 1});
  EXPECT_EQ(s.pact, (std::vector<std::uint8_t>{0, 0}));
}

TEST(ContactStore, WallChangesKeepEachSlotWithItsWallId) {
  // Walls (0, 5) -> (7, 5, 0), wall 5 a plate (six sites: two caps, four edges) and 7 too: wall 5
  // and the floor keep their slots at their new indices, wall 7 starts empty; then (5) alone
  // drops the floor's.
  ContactStore s;
  s.reset(2, {2, 6});
  EXPECT_EQ(s.stride(), 8u);
  s.wslot[s.wall_index(0, 0, 0)] = {Vec3{1, 0, 0}, 0.1, 0, true};
  s.wslot[s.wall_index(1, 1, 1)] = {Vec3{0, 2, 0}, 0.2, 0.7, true};
  s.wslot[s.wall_index(1, 1, 4)] = {Vec3{0, 0, 4}, 0.3, 0.9, true};  // the plate's edge 2
  s.remap_walls(2, {0, 5}, {7, 5, 0}, {6, 6, 2});
  ASSERT_EQ(s.walls(), 3u);
  EXPECT_TRUE(s.fits(2, {6, 6, 2}));
  EXPECT_FALSE(s.fits(2, {2, 6, 2}));
  EXPECT_EQ(s.wslot[s.wall_index(0, 2, 0)].xi.x, 1.0);
  EXPECT_EQ(s.wslot[s.wall_index(1, 1, 1)].slip, 0.7);
  EXPECT_EQ(s.wslot[s.wall_index(1, 1, 4)].xi.z, 4.0);
  for (std::size_t k = 0; k < 2; ++k)
    for (int c = 0; c < 6; ++c) EXPECT_FALSE(s.wslot[s.wall_index(k, 0, c)].active);
  s.remap_walls(2, {7, 5, 0}, {5}, {6});
  EXPECT_EQ(s.wslot.size(), 12u);
  EXPECT_EQ(s.wslot[s.wall_index(1, 0, 1)].xi.y, 2.0);
  EXPECT_EQ(s.wslot[s.wall_index(1, 0, 4)].slip, 0.9);
  EXPECT_FALSE(s.wslot[s.wall_index(0, 0, 0)].active);
}

TEST(ContactStore, CheckpointsAreKeyedByRodIdAndWallIdNotByLayout) {
  // Saved from one layout, loaded into another (a different internal order and pair slots, as
  // after a restore's fresh list build): every history lands on the same rods and wall.
  const std::vector<std::int64_t> ids{100, 17, 42};
  const std::vector<Wall> walls{wall_with_id(0), wall_with_id(3)};
  const PairLayout a = layout({0, 1, 2}, {{0, 1}, {0, 2}, {1, 2}}, {0, 1, 2});
  ContactStore s = empty_store(a, 2);
  s.pact[1] = pair::kInContact | pair::kSpringCap;  // rods 100 and 42
  s.pdat[1] = {Vec3{0.5, -0.5, 0}, 0.03};
  s.pslip[1] = 0.125;
  s.wslot[s.wall_index(2, 1, 1)] = {Vec3{0, 0, 3}, 0.05, 0.0625, true, true, true, false};  // rod 42, wall 3
  CheckpointData c;
  s.save(a, ids, walls, c);
  ASSERT_EQ(c.pair_history.size(), 1u);
  EXPECT_EQ(c.pair_history[0].id_i, 100);
  EXPECT_EQ(c.pair_history[0].id_j, 42);
  EXPECT_EQ(c.pair_history[0].flags, pair::kInContact | pair::kSpringCap);
  ASSERT_EQ(c.floor_history.size(), 1u);
  EXPECT_EQ(c.floor_history[0].id, 42);
  EXPECT_EQ(c.floor_history[0].wall, 3);
  EXPECT_EQ(c.floor_history[0].cap, 1);
  EXPECT_EQ(c.floor_history[0].flags, 0x80 | 1 | 2);

  // The same rods in another order, the walls reordered and one more.
  const PairLayout b = layout({2, 0, 1}, {{0, 1}, {0, 2}, {1, 2}}, {2, 0, 1});
  const std::vector<Wall> walls_b{wall_with_id(3), wall_with_id(9), wall_with_id(0)};
  ContactStore t = empty_store(b, 3);
  const ContactStore::SavedBits bits = t.load(c, b, ids, walls_b);
  const int q = slot_of_pair(b, 0, 2);
  EXPECT_EQ(t.pact[q], pair::kInContact);  // the bits come back with apply(), after the re-evaluation
  EXPECT_EQ(t.pdat[q].xi.x, 0.5);
  EXPECT_EQ(t.pslip[q], 0.125);
  const std::size_t slot = t.wall_index(static_cast<std::size_t>(b.rank[2]), 0, 1);
  EXPECT_TRUE(t.wslot[slot].active);
  EXPECT_EQ(t.wslot[slot].xi.z, 3.0);
  EXPECT_EQ(t.wslot[slot].slip, 0.0625);
  t.apply(bits);
  EXPECT_EQ(t.pact[q], pair::kInContact | pair::kSpringCap);
  EXPECT_TRUE(t.wslot[slot].sliding);
  EXPECT_TRUE(t.wslot[slot].spring_cap);
  EXPECT_FALSE(t.wslot[slot].opening);
  EXPECT_EQ(std::count_if(t.wslot.begin(), t.wslot.end(), [](const WallSlot& w) { return w.active; }), 1);

  // A wall that is no longer in force: its contacts are dropped, not misplaced.
  ContactStore u = empty_store(b, 1);
  u.load(c, b, ids, {wall_with_id(0)});
  EXPECT_EQ(std::count_if(u.wslot.begin(), u.wslot.end(), [](const WallSlot& w) { return w.active; }), 0);
}

TEST(ContactStore, CheckpointErrorsNameWhatIsWrong) {
  const std::vector<std::int64_t> ids{1, 2, 3};
  const PairLayout L = layout({0, 1, 2}, {{0, 1}}, {0});
  CheckpointData unknown;
  unknown.pair_history.push_back({1, 99, Vec3{}, 0, 0});
  ContactStore s = empty_store(L, 0);
  EXPECT_THROW(s.load(unknown, L, ids, {}), InputError);
  CheckpointData unlisted;
  unlisted.pair_history.push_back({1, 3, Vec3{}, 0, 0});  // rods 1 and 3 are not a listed pair
  EXPECT_THROW(s.load(unlisted, L, ids, {}), InputError);
  CheckpointData bad_cap;
  bad_cap.floor_history.push_back({2, 2, Vec3{}, 0, 0, 0});  // a plane has sites 0 and 1 only
  ContactStore t = empty_store(L, 1);
  EXPECT_THROW(t.load(bad_cap, L, ids, {wall_with_id(0)}), InputError);
  // A store laid out for other walls is a caller's mistake, not a bad file.
  EXPECT_THROW(s.load(bad_cap, L, ids, {wall_with_id(0)}), std::logic_error);
}

TEST(ContactStore, KeepSpringsUndoesAnEvaluationAndCopiesAreIndependent) {
  const PairLayout L = layout({0, 1}, {{0, 1}}, {0});
  ContactStore s = empty_store(L, 1);
  s.pact[0] = pair::kInContact;
  s.pdat[0].xi = Vec3{1, 1, 1};
  s.pslip[0] = 0.5;
  s.wslot[0] = {Vec3{2, 0, 0}, 0.1, 0.25, true};
  ContactStore before;
  before.copy_from(s);
  s.pdat[0].xi = Vec3{9, 9, 9};  // what an evaluation advanced
  s.pslip[0] = 0.75;
  s.wslot[0].xi = Vec3{3, 0, 0};
  s.wslot[0].slip = 0.5;
  s.wslot[0].overlap = 0.2;  // bookkeeping it refreshed stays
  s.keep_springs(before);
  EXPECT_EQ(s.pdat[0].xi.x, 1.0);
  EXPECT_EQ(s.pslip[0], 0.5);
  EXPECT_EQ(s.wslot[0].xi.x, 2.0);
  EXPECT_EQ(s.wslot[0].slip, 0.25);
  EXPECT_EQ(s.wslot[0].overlap, 0.2);
  s.reset_slip();
  EXPECT_EQ(s.pslip[0], 0.0);
  EXPECT_EQ(s.wslot[0].slip, 0.0);
  EXPECT_EQ(before.pslip[0], 0.5);
  s.clear_springs();
  EXPECT_EQ(s.pdat[0].xi.y, 0.0);
  EXPECT_FALSE(s.wslot[0].active);
  EXPECT_EQ(before.wslot[0].xi.x, 2.0);
}
