#pragma once
// Fig. 7: side and end contacts per rod versus height, and the fraction f of rods with end
// contacts at both ends (the f of z = 8 + 2f for frictionless packings).
//
// Counting rules. The contact list holds each rod-rod pair once (id_j >= 0) and each floor
// contact once (id_j = -1). A rod-rod contact counts for rod i as an end contact if end_i, else
// as a side contact, and likewise for rod j with end_j. An end contact sits at the end s = -l/2
// when s < 0 and at s = +l/2 when s > 0 (s = 0, only possible for spheres, marks both). Floor
// contacts are counted apart (per rod, and by cap for the "with floor" variant of f).
#include <cstdint>
#include <vector>

#include "analysis/profile.hpp"
#include "core/contact_record.hpp"
#include "core/state.hpp"

namespace rodpile::analysis {

struct RodContacts {
  std::vector<int> side;                              ///< rod-rod side contacts per slot
  std::vector<int> end;                               ///< rod-rod end contacts per slot
  std::vector<int> floor;                             ///< floor contacts per slot
  std::vector<std::uint8_t> end_minus, end_plus;      ///< a rod-rod end contact at s = -l/2 / +l/2
  std::vector<std::uint8_t> floor_minus, floor_plus;  ///< a floor contact at cap 0 / cap 1
  std::size_t n_rod_rod = 0, n_floor = 0;
  std::size_t n_wall = 0;       ///< contacts with [[walls]] walls other than the floor (not counted per rod)
  std::size_t n_unmatched = 0;  ///< contacts naming an id that is not in the state (ignored)
};

RodContacts count_rod_contacts(const State& st, const ContactList& contacts);

struct ContactSummary {
  double side_per_rod = 0;          ///< <z_side>
  double end_per_rod = 0;           ///< <z_end>
  double floor_per_rod = 0;         ///< floor contacts / N
  double z_per_rod = 0;             ///< rod-rod contacts per rod, side + end = 2 N_rr / N
  double frac_both_ends = 0;        ///< rods with rod-rod end contacts at both ends / N
  double frac_both_ends_floor = 0;  ///< same, a floor contact at a cap also counting
  double frac_one_end = 0;          ///< rods with rod-rod end contacts at exactly one end / N
  double frac_rattlers = 0;         ///< rods without any contact / N
};

ContactSummary summarize_contacts(const RodContacts& rc);

/// Per-rod averages in bins of the rod centre's h/h_max (h = z - z0). Columns:
/// rods (rods per bin per frame), h_mean, side_per_rod, end_per_rod, floor_per_rod, z_per_rod,
/// frac_both_ends, frac_one_end.
Profile contact_profile(const State& st, const RodContacts& rc, double z0, double h_max, int n_bins);

}  // namespace rodpile::analysis
