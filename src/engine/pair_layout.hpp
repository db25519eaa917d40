#pragma once
// The engine's internal order and its pair layout, made at each neighbour-list build: rods in the
// list's Morton order, pairs bucketed by their smaller internal index, and per rod the gather
// entries of its pairs. Everything else indexed by pair or by internal rod (the contact histories
// in engine/contact_store.hpp, the force loop's records) follows this layout.
#include <cstdint>
#include <vector>

#include "core/reserve.hpp"
#include "engine/pair_batch.hpp"

namespace rodpile {

struct PairLayout {
  std::vector<std::int32_t> perm, rank;  ///< perm[k]: state index of internal rod k; rank: inverse
  /// Listed pair q by internal index: i is the rod of smaller state index. Sorted by (smaller,
  /// larger) internal index.
  std::vector<pair::PairIdx> pij;
  std::vector<std::int32_t> csr_off;  ///< per internal rod: its pairs, 2q + (1 if it is j), ordered
  std::vector<std::int32_t> csr;      ///<   by the partner's state index (fixed summation order)

  std::size_t rods() const { return perm.size(); }
  std::size_t pairs() const { return pij.size(); }
  /// State indices (a < b) of pair q.
  std::int32_t state_i(std::int32_t q) const { return perm[pij[q].i]; }
  std::int32_t state_j(std::int32_t q) const { return perm[pij[q].j]; }

  /// Calls f(q) for every listed pair q in (state index i, state index j) order, the order of the
  /// rod pairs themselves: sums over pairs then do not depend on the internal order.
  template <class F>
  void visit_in_order(F&& f) const {
    if (pij.empty()) return;
    for (const std::int32_t k : rank)
      for (std::int32_t e = csr_off[k]; e < csr_off[k + 1]; ++e)
        if ((csr[e] & 1) == 0) f(csr[e] >> 1);
  }

  /// The identity order for n rods, without pairs (until the next list build lays them out).
  void identity(std::size_t n) {
    perm.resize(n);
    rank.resize(n);
    for (std::size_t k = 0; k < n; ++k) perm[k] = rank[k] = static_cast<std::int32_t>(k);
    pij.clear();
    csr_off.assign(n + 1, 0);
    csr.clear();
  }

  /// = o, keeping capacity (see core/reserve.hpp).
  void copy_from(const PairLayout& o) {
    copy_with_slack(perm, o.perm);
    copy_with_slack(rank, o.rank);
    copy_with_slack(pij, o.pij);
    copy_with_slack(csr_off, o.csr_off);
    copy_with_slack(csr, o.csr);
  }
};

}  // namespace rodpile
