#include "analysis/contacts.hpp"

#include "analysis/common.hpp"

namespace rodpile::analysis {

namespace {
void mark_end(RodContacts& rc, std::size_t i, double s) {
  if (s <= 0) rc.end_minus[i] = 1;
  if (s >= 0) rc.end_plus[i] = 1;
}
}  // namespace

RodContacts count_rod_contacts(const State& st, const ContactList& contacts) {
  const std::size_t n = st.size();
  RodContacts rc;
  rc.side.assign(n, 0);
  rc.end.assign(n, 0);
  rc.floor.assign(n, 0);
  rc.end_minus.assign(n, 0);
  rc.end_plus.assign(n, 0);
  rc.floor_minus.assign(n, 0);
  rc.floor_plus.assign(n, 0);
  const IdIndex index(st);
  for (const ContactRecord& c : contacts) {
    const std::ptrdiff_t i = index(c.id_i);
    if (i < 0) {
      ++rc.n_unmatched;
      continue;
    }
    if (is_wall_contact(c) && !is_floor_contact(c)) {
      ++rc.n_wall;
      continue;
    }
    if (c.id_j < 0) {
      ++rc.n_floor;
      ++rc.floor[i];
      if (c.cap == 0) rc.floor_minus[i] = 1;
      if (c.cap == 1) rc.floor_plus[i] = 1;
      continue;
    }
    const std::ptrdiff_t j = index(c.id_j);
    if (j < 0) {
      ++rc.n_unmatched;
      continue;
    }
    ++rc.n_rod_rod;
    if (c.end_i) {
      ++rc.end[i];
      mark_end(rc, i, c.s_i);
    } else {
      ++rc.side[i];
    }
    if (c.end_j) {
      ++rc.end[j];
      mark_end(rc, j, c.s_j);
    } else {
      ++rc.side[j];
    }
  }
  return rc;
}

ContactSummary summarize_contacts(const RodContacts& rc) {
  ContactSummary s;
  const std::size_t n = rc.side.size();
  if (n == 0) return s;
  double side = 0, end = 0, floor = 0, both = 0, both_f = 0, one = 0, ratt = 0;
  for (std::size_t i = 0; i < n; ++i) {
    side += rc.side[i];
    end += rc.end[i];
    floor += rc.floor[i];
    const bool m = rc.end_minus[i], p = rc.end_plus[i];
    both += (m && p);
    one += (m != p);
    both_f += ((m || rc.floor_minus[i]) && (p || rc.floor_plus[i]));
    ratt += (rc.side[i] + rc.end[i] + rc.floor[i] == 0);
  }
  const double N = static_cast<double>(n);
  s.side_per_rod = side / N;
  s.end_per_rod = end / N;
  s.floor_per_rod = floor / N;
  s.z_per_rod = (side + end) / N;
  s.frac_both_ends = both / N;
  s.frac_both_ends_floor = both_f / N;
  s.frac_one_end = one / N;
  s.frac_rattlers = ratt / N;
  return s;
}

Profile contact_profile(const State& st, const RodContacts& rc, double z0, double h_max, int n_bins) {
  Profile p(BinAxis{"h_over_hmax", "1", 0.0, 1.0, n_bins});
  const int c_rods = p.add_column("rods", "1/frame");
  const int c_h = p.add_column("h_mean", "d");
  const int c_side = p.add_column("side_per_rod", "1");
  const int c_end = p.add_column("end_per_rod", "1");
  const int c_floor = p.add_column("floor_per_rod", "1");
  const int c_z = p.add_column("z_per_rod", "1");
  const int c_both = p.add_column("frac_both_ends", "1");
  const int c_one = p.add_column("frac_one_end", "1");
  std::vector<double> rods(n_bins, 0.0);
  for (std::size_t i = 0; i < st.size(); ++i) {
    const double h = st.pos[i].z - z0;
    const int b = p.axis().bin(h_max > 0 ? h / h_max : 0.0);
    rods[b] += 1;
    p.add(c_h, b, h);
    p.add(c_side, b, rc.side[i]);
    p.add(c_end, b, rc.end[i]);
    p.add(c_floor, b, rc.floor[i]);
    p.add(c_z, b, rc.side[i] + rc.end[i]);
    p.add(c_both, b, (rc.end_minus[i] && rc.end_plus[i]) ? 1.0 : 0.0);
    p.add(c_one, b, (rc.end_minus[i] != rc.end_plus[i]) ? 1.0 : 0.0);
  }
  for (int b = 0; b < n_bins; ++b) p.add(c_rods, b, rods[b]);
  return p;
}

}  // namespace rodpile::analysis
