#include "engine/contact_store.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <unordered_map>

#include "core/errors.hpp"
#include "core/reserve.hpp"

namespace rodpile {

void ContactStore::lay_out(const Sites& sites) {
  off_.assign(sites.size() + 1, 0);
  for (std::size_t w = 0; w < sites.size(); ++w) off_[w + 1] = off_[w] + static_cast<std::size_t>(sites[w]);
}

bool ContactStore::fits(std::size_t n, const Sites& s) const {
  if (s.size() != walls() || wslot.size() != n * stride()) return false;
  for (std::size_t w = 0; w < s.size(); ++w)
    if (sites(w) != s[w]) return false;
  return true;
}

void ContactStore::reset(std::size_t n, const Sites& sites) {
  clear_pairs();
  reset_walls(n, sites);
}

void ContactStore::reset_walls(std::size_t n, const Sites& sites) {
  lay_out(sites);
  wslot.assign(n * stride(), WallSlot{});
}

void ContactStore::clear_pairs() {
  pact.clear();
  pdat.clear();
  pslip.clear();
}

void ContactStore::begin_relayout(const PairLayout& old) {
  open_.clear();
  if (pact.size() != old.pairs()) return;
  old.visit_in_order([&](std::int32_t q) {
    if (pact[q]) open_.push_back({old.state_i(q), old.state_j(q), q});
  });
}

void ContactStore::follow_rods(const std::vector<std::int32_t>& old_rank,
                               const std::vector<std::int32_t>& perm) {
  const std::size_t n = perm.size(), nws = stride();
  if (old_rank.size() != n || wslot.size() != nws * n) {
    wslot.assign(nws * n, WallSlot{});
    return;
  }
  wslot_new_.resize(nws * n);
  for (std::size_t k = 0; k < n; ++k) {
    const std::size_t ko = static_cast<std::size_t>(old_rank[perm[k]]);
    std::copy_n(wslot.begin() + static_cast<std::ptrdiff_t>(nws * ko), nws,
                wslot_new_.begin() + static_cast<std::ptrdiff_t>(nws * k));
  }
  wslot.swap(wslot_new_);
}

void ContactStore::carry_pairs(const std::vector<std::pair<std::int32_t, std::int32_t>>& pairs,
                               const std::vector<std::int32_t>& slot_of) {
  const std::size_t np = pairs.size();
  assign_with_slack(pact_new_, np, std::uint8_t{0});
  assign_with_slack(pdat_new_, np, pair::PairData{});
  assign_with_slack(pslip_new_, np, 0.0);
  // Both lists are sorted by (a, b): one merge.
  std::size_t o = 0;
  for (std::size_t p = 0; p < np; ++p) {
    const std::int32_t a = pairs[p].first, b = pairs[p].second;
    while (o < open_.size() && (open_[o].a < a || (open_[o].a == a && open_[o].b < b))) ++o;
    if (o < open_.size() && open_[o].a == a && open_[o].b == b) {
      const std::size_t s = static_cast<std::size_t>(slot_of[p]);
      pdat_new_[s] = pdat[open_[o].q];
      pact_new_[s] = pact[open_[o].q];
      pslip_new_[s] = pslip[open_[o].q];
    }
  }
  pact.swap(pact_new_);
  pdat.swap(pdat_new_);
  pslip.swap(pslip_new_);
  open_.clear();
}

void ContactStore::remap_walls(std::size_t n, const std::vector<int>& old_ids,
                               const std::vector<int>& new_ids, const Sites& new_sites) {
  ContactStore to;
  to.lay_out(new_sites);
  to.wslot.assign(n * to.stride(), WallSlot{});
  if (old_ids.size() == walls() && wslot.size() == n * stride())
    for (std::size_t w = 0; w < new_ids.size(); ++w)
      for (std::size_t v = 0; v < old_ids.size(); ++v)
        if (old_ids[v] == new_ids[w])
          for (std::size_t k = 0; k < n; ++k)
            for (int c = 0; c < std::min(sites(v), to.sites(w)); ++c)
              to.wslot[to.wall_index(k, w, c)] = wslot[wall_index(k, v, c)];
  off_.swap(to.off_);
  wslot.swap(to.wslot);
}

void ContactStore::reset_slip() {
  std::fill(pslip.begin(), pslip.end(), 0.0);
  for (WallSlot& f : wslot) f.slip = 0.0;
}

void ContactStore::clear_springs() {
  for (auto& s : pdat) s.xi = Vec3{};
  std::fill(pslip.begin(), pslip.end(), 0.0);
  for (auto& f : wslot) f = WallSlot{};
}

void ContactStore::keep_springs(const ContactStore& before) {
  for (std::size_t q = 0; q < pdat.size(); ++q)
    if (pact[q]) {
      pdat[q].xi = before.pdat[q].xi;
      pslip[q] = before.pslip[q];
    }
  for (std::size_t k = 0; k < wslot.size(); ++k)
    if (wslot[k].active) {
      wslot[k].xi = before.wslot[k].xi;
      wslot[k].slip = before.wslot[k].slip;
    }
}

void ContactStore::copy_from(const ContactStore& o) {
  copy_with_slack(off_, o.off_);
  copy_with_slack(pact, o.pact);
  copy_with_slack(pdat, o.pdat);
  copy_with_slack(pslip, o.pslip);
  copy_with_slack(wslot, o.wslot);
}

void ContactStore::save(const PairLayout& L, const std::vector<std::int64_t>& ids,
                        const std::vector<Wall>& walls, CheckpointData& c) const {
  L.visit_in_order([&](std::int32_t q) {
    if (pact[q])
      c.pair_history.push_back({ids[L.state_i(q)], ids[L.state_j(q)], pdat[q].xi, pslip[q], pact[q]});
  });
  visit_wall_contacts(L, [&](std::size_t i, std::size_t w, int cap, const WallSlot& s) {
    const auto flags =
        static_cast<std::uint8_t>(0x80 | (s.sliding ? 1 : 0) | (s.spring_cap ? 2 : 0) | (s.opening ? 4 : 0));
    c.floor_history.push_back({ids[i], cap, s.xi, s.slip, flags, walls[w].id});
  });
}

ContactStore::SavedBits ContactStore::load(const CheckpointData& c, const PairLayout& L,
                                           const std::vector<std::int64_t>& ids,
                                           const std::vector<Wall>& walls) {
  if (walls.size() != this->walls() || pact.size() != L.pairs())
    throw std::logic_error("ContactStore::load: the store is not laid out for these walls and pairs");
  std::unordered_map<std::int64_t, std::int32_t> index;
  for (std::size_t i = 0; i < ids.size(); ++i) index[ids[i]] = static_cast<std::int32_t>(i);
  const auto key = [](std::int64_t a, std::int64_t b) {
    return (static_cast<std::uint64_t>(a) << 32) ^ static_cast<std::uint64_t>(b);
  };
  std::unordered_map<std::uint64_t, std::size_t> slot_of;
  for (std::size_t q = 0; q < L.pairs(); ++q)
    slot_of[key(L.state_i(static_cast<std::int32_t>(q)), L.state_j(static_cast<std::int32_t>(q)))] = q;
  SavedBits saved;
  for (const PairHistory& h : c.pair_history) {
    auto a = index.find(h.id_i), b = index.find(h.id_j);
    if (a == index.end() || b == index.end())
      throw InputError("checkpoint contact refers to an unknown rod id");
    std::int32_t i = a->second, j = b->second;
    if (i > j) std::swap(i, j);
    auto it = slot_of.find(key(i, j));
    if (it == slot_of.end()) throw InputError("checkpoint contact between rods not in contact");
    pdat[it->second].xi = h.xi;
    pslip[it->second] = h.slip;
    pact[it->second] = pair::kInContact;
    if (h.flags & pair::kInContact) saved.pairs.emplace_back(it->second, h.flags);
  }
  for (const FloorHistory& h : c.floor_history) {
    auto a = index.find(h.id);
    if (a == index.end() || h.cap < 0) throw InputError("checkpoint wall contact is invalid");
    std::size_t w = 0;
    while (w < walls.size() && walls[w].id != h.wall) ++w;
    if (w == walls.size()) continue;  // a wall not in force (see above)
    if (h.cap >= sites(w))
      throw InputError("checkpoint wall contact at site " + std::to_string(h.cap) + " of wall " +
                       std::to_string(h.wall) + ", which has " + std::to_string(sites(w)));
    const std::size_t s = wall_index(static_cast<std::size_t>(L.rank[a->second]), w, h.cap);
    wslot[s].xi = h.xi;
    wslot[s].slip = h.slip;
    wslot[s].active = true;
    if (h.flags & 0x80) saved.walls.emplace_back(s, h.flags);
  }
  return saved;
}

void ContactStore::apply(const SavedBits& b) {
  for (const auto& [q, bits] : b.pairs) pact[q] = bits;
  for (const auto& [s, bits] : b.walls) {
    wslot[s].sliding = bits & 1;
    wslot[s].spring_cap = bits & 2;
    wslot[s].opening = bits & 4;
  }
}

}  // namespace rodpile
