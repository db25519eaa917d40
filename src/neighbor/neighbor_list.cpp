#include "neighbor/neighbor_list.hpp"

// Broad phase: every backbone (centre c, axis u, half-length h = l/2) is cut into n_sub equal
// sub-segments of length s = l / n_sub <= seg_len, and the sub-segment centres are binned on a
// cell grid. If backbones i and j come closer than rc = d + skin, the closest point on j is within
// s/2 of a sub-segment centre of j, so that centre lies within rc + s/2 of backbone i (the
// "tube" test), and within rc + s of a sub-segment centre of i. Cells are at least rc + s wide, so
// the 27 cells around each of rod i's sub-segment centres hold every such point. For each rod i
// those cells are scanned once each, the rods j > i owning a point inside the tube are collected,
// duplicates removed (sort + unique), and the survivors tested with the exact segment distance.
//
// Rods are visited in Morton order of their position (cache locality), in blocks that each
// write their own pair buffer, rod by rod with j ascending. Each rod's run is then copied to its
// offset in the final list, which therefore comes out sorted and independent of the thread count.
// Cost per build: O(N n_sub) binning plus O(N * points near a rod), linear in N at fixed density.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>

#include "core/reserve.hpp"
#include "geometry/segment_distance.hpp"

namespace rodpile {

namespace {

using PairVec = std::vector<std::pair<std::int32_t, std::int32_t>>;

/// Room for the rounding of a distance bound [d]: bounds and distances are O(100) d with errors
/// of O(1e-13) d.
constexpr double kBoundMargin = 1e-9;

/// Squared backbone-backbone distance of rods i and j (minimum image on periodic axes). The
/// single definition shared by the list and the brute-force oracle, so both agree bit for bit.
inline double backbone_dist2(const Box& box, const Vec3& ci, const Vec3& ui, const Vec3& cj, const Vec3& uj,
                             double h) {
  const Vec3 dr = box.minimum_image(cj - ci);
  return closest_points(ci, ui, h, ci + dr, uj, h).dist2;
}

const char* axis_name(int k) { return k == 0 ? "x" : (k == 1 ? "y" : "z"); }

void check_box(const State& st, double skin) {
  const double lmin = 2.0 * (st.shape.length + st.shape.diameter + skin);
  for (int k = 0; k < 3; ++k) {
    if (!st.box.periodic[k]) continue;
    const double L = st.box.length(k);
    if (!(L >= lmin)) {
      std::ostringstream os;
      os << "NeighborList: periodic axis " << axis_name(k) << " has length " << L
         << ", below the minimum 2 (l + d + skin) = " << lmin << " needed for the minimum image";
      throw std::invalid_argument(os.str());
    }
  }
}

using Point = detail::NeighborPoint;

/// Interleave the low 21 bits of three cell coordinates (Morton / Z order).
std::uint64_t spread3(std::uint32_t v) {
  std::uint64_t x = v & 0x1fffffu;
  x = (x | x << 32) & 0x1f00000000ffffull;
  x = (x | x << 16) & 0x1f0000ff0000ffull;
  x = (x | x << 8) & 0x100f00f00f00f00full;
  x = (x | x << 4) & 0x10c30c30c30c30c3ull;
  x = (x | x << 2) & 0x1249249249249249ull;
  return x;
}
std::uint64_t morton3(std::uint32_t x, std::uint32_t y, std::uint32_t z) {
  return spread3(x) | spread3(y) << 1 | spread3(z) << 2;
}

/// Neighbouring cells of one cell along one axis: index and the shift that brings the cell next
/// to the query cell (periodic wrap).
struct AxisNeighbors {
  int n = 0;
  int cell[3];
  double shift[3];
};

struct Grid {
  std::array<int, 3> n{1, 1, 1};
  std::array<double, 3> lo{0, 0, 0};
  std::array<double, 3> inv{0, 0, 0};  ///< cells per unit length
  std::array<double, 3> len{0, 0, 0};  ///< periodic length (periodic axes)
  std::array<bool, 3> periodic{false, false, false};
  std::array<bool, 3> mi{false, false, false};  ///< periodic axis too short for fixed shifts

  int coord(int k, double x) const {
    const double f = (x - lo[k]) * inv[k];
    int c = f > 0 ? static_cast<int>(f) : 0;
    return c < n[k] ? c : n[k] - 1;
  }

  AxisNeighbors neighbors(int k, int c) const {
    AxisNeighbors a;
    if (periodic[k] && n[k] < 3) {  // every cell once (shifts unused: mi[k] is set)
      for (int m = 0; m < n[k]; ++m) {
        a.cell[a.n] = m;
        a.shift[a.n] = 0;
        ++a.n;
      }
      return a;
    }
    for (int o = -1; o <= 1; ++o) {
      int m = c + o;
      double s = 0;
      if (periodic[k]) {
        if (m < 0) {
          m += n[k];
          s = -len[k];
        } else if (m >= n[k]) {
          m -= n[k];
          s = len[k];
        }
      } else if (m < 0 || m >= n[k]) {
        continue;
      }
      a.cell[a.n] = m;
      a.shift[a.n] = s;
      ++a.n;
    }
    return a;
  }
};

inline double wrap_into(double x, double lo, double L) { return x - L * std::floor((x - lo) / L); }

}  // namespace

void NeighborList::build(const State& st) {
  const auto t0 = std::chrono::steady_clock::now();
  // The outer pairs' distance bounds carry over only from a completed build with an outer list.
  const bool bounds_carry = built_ && outer_valid_ && outer_lb_.size() == outer_pairs_.size() &&
                            ref_pos_.size() == st.size() && ref_axis_.size() == st.size();
  built_ = false;  // until this build completes (it may throw)
  stats_.requeried = 0;
  stats_.bound_skipped = 0;
  const Box& box = st.box;
  check_box(st, skin_);

  const std::size_t n_rods = st.size();
  const int N = static_cast<int>(n_rods);
  const double d = st.shape.diameter;
  const double l = st.shape.length;
  const double h = 0.5 * l;
  const double rc = d + skin_;

  // Reference configuration for needs_rebuild, and the axes used below; with the bounds, each
  // rod's displacement from the previous reference first.
  ref_axis_.resize(n_rods);
  if (bounds_carry) move_.resize(n_rods);
  for (int i = 0; i < N; ++i) {
    if (!isfinite(st.pos[i]))
      throw std::invalid_argument("NeighborList: rod " + std::to_string(i) + " has a non-finite position");
    const Vec3 u = st.axis(i);
    if (bounds_carry)
      move_[i] = backbone_displacement(box.minimum_image(st.pos[i] - ref_pos_[i]), u - ref_axis_[i], h);
    ref_axis_[i] = u;
  }
  ref_pos_.assign(st.pos.begin(), st.pos.end());
  ref_box_ = box;
  ref_length_ = l;
  ref_diameter_ = d;

  // The outer list needs the minimum image to stay unique at its larger cutoff.
  double margin = outer_margin_ >= 0.0 ? outer_margin_ : outer_margin_for(l, d, skin_);
  for (int k = 0; k < 3; ++k)
    if (box.periodic[k] && !(box.length(k) >= 2.0 * (l + rc + margin))) margin = 0.0;
  std::int64_t n_candidates = 0;
  if (margin > 0.0) {
    std::int64_t grid_candidates = -1;
    const OuterCover cover = outer_cover(st, margin);
    if (cover == OuterCover::kFull) {
      outer_valid_ = false;  // until the outer list is complete (the build may throw)
      grid_candidates = grid_build(box, l, n_rods, st.pos.data(), ref_axis_.data(), rc + margin, nullptr,
                                   outer_pairs_, outer_dist2_);
      outer_pos_.assign(st.pos.begin(), st.pos.end());
      outer_axis_ = ref_axis_;
      outer_box_ = box;
      outer_length_ = l;
      outer_diameter_ = d;
      outer_skin_ = skin_;
      outer_used_ = margin;
      outer_valid_ = true;
      ob_.assign(n_rods, 0.0);
      ++outer_version_;
      ++stats_.grid_builds;
    } else if (cover == OuterCover::kPartial) {
      outer_valid_ = false;  // the re-queried rods' references move first; the update may throw
      requery_outer(st, rc + margin);
      outer_valid_ = true;
      ++outer_version_;
      ++stats_.partial_builds;
    }
    // Every pair now closer than rc was closer than rc + margin in the outer list's reference
    // configuration (each backbone point moved at most margin / 2 since its rod's reference):
    // filter the outer pairs by their exact distance now.
    // Right after a full build the grid has just computed those distances (same function, same
    // arguments), so they are only recomputed at a refilter.
    // A carried bound less both rods' displacements is still a bound: a pair whose bound is
    // beyond rc (with room for the rounding of the distances) is not in the list, as its exact
    // distance would say; the list and its distances are the same either way.
    const bool fresh = grid_candidates >= 0;
    const bool use_bounds = !fresh && bounds_carry;
    const std::size_t no = outer_pairs_.size();
    keep_.resize(no);
    outer_lb_.resize(no);
    const double rc2 = rc * rc;
    const double* const move = move_.data();
    const long long NO = static_cast<long long>(no);
    long long skipped = 0;
#pragma omp parallel for schedule(static) reduction(+ : skipped) if (NO > 4096)
    for (long long q = 0; q < NO; ++q) {
      if (!fresh) {
        const auto [i, j] = outer_pairs_[q];
        if (use_bounds) {
          const double lb = outer_lb_[q] - move[i] - move[j];
          if (lb > rc + kBoundMargin) {
            outer_lb_[q] = lb;
            keep_[q] = 0;
            ++skipped;
            continue;
          }
        }
        outer_dist2_[q] = backbone_dist2(box, st.pos[i], ref_axis_[i], st.pos[j], ref_axis_[j], h);
      }
      outer_lb_[q] = std::sqrt(outer_dist2_[q]);
      keep_[q] = outer_dist2_[q] < rc2;
    }
    std::size_t n_keep = 0;
    for (std::size_t q = 0; q < no; ++q) n_keep += keep_[q];
    resize_with_slack(pairs_, n_keep);
    resize_with_slack(pair_dist2_, n_keep);
    std::size_t m = 0;
    for (std::size_t q = 0; q < no; ++q) {
      if (!keep_[q]) continue;
      pairs_[m] = outer_pairs_[q];
      pair_dist2_[m++] = outer_dist2_[q];
    }
    // Tested exactly at this build: the grid's candidates at a full build, else the outer pairs
    // that their bounds did not settle.
    n_candidates = fresh ? grid_candidates : static_cast<std::int64_t>(no) - skipped;
    stats_.bound_skipped = skipped;
  } else {
    outer_valid_ = false;
    n_candidates =
        grid_build(box, l, n_rods, st.pos.data(), ref_axis_.data(), rc, nullptr, pairs_, pair_dist2_);
    ++stats_.grid_builds;
  }

  built_ = true;
  ++stats_.builds;
  stats_.candidates = n_candidates;
  stats_.n_pairs = static_cast<std::int64_t>(pairs_.size());
  stats_.candidates_per_rod = N > 0 ? 2.0 * static_cast<double>(n_candidates) / N : 0.0;
  stats_.pairs_per_rod = N > 0 ? 2.0 * static_cast<double>(pairs_.size()) / N : 0.0;
  stats_.outer_margin = margin;
  stats_.last_build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

NeighborList::OuterCover NeighborList::outer_cover(const State& st, double margin) {
  if (!outer_valid_ || outer_used_ != margin || outer_skin_ != skin_ || st.size() != outer_pos_.size())
    return OuterCover::kFull;
  const Box& b = st.box;
  if (!(b.lo == outer_box_.lo) || !(b.hi == outer_box_.hi) || b.periodic != outer_box_.periodic)
    return OuterCover::kFull;
  if (st.shape.length != outer_length_ || st.shape.diameter != outer_diameter_) return OuterCover::kFull;
  const double h = 0.5 * st.shape.length;
  const long long N = static_cast<long long>(st.size());
  requery_.resize(st.size());
  ob_.resize(st.size());
  long long movers = 0, requery = 0;
#pragma omp parallel for schedule(static) reduction(+ : movers, requery) if (N > 4096)
  for (long long i = 0; i < N; ++i) {
    const double disp =
        backbone_displacement(b.minimum_image(st.pos[i] - outer_pos_[i]), ref_axis_[i] - outer_axis_[i], h);
    ob_[i] = disp;
    // Two rods' displacements must fit in the margin, with room for the rounding of the
    // distances (far below 1e-9 d); not "<=": NaN also fails. A rod past a quarter of the margin
    // is re-queried once some rod is past half of it, so the next update is not due at once.
    movers += !(2.0 * disp + 1e-9 <= margin);
    const bool q = !(4.0 * disp + 1e-9 <= margin);
    requery_[i] = q;
    requery += q;
  }
  if (movers == 0) return OuterCover::kCovers;
  // Re-querying a rod scans as many points as a full build spends on it: beyond a quarter of the
  // rods the full build is about as cheap, and it also re-centres everything.
  if (4 * requery > N) return OuterCover::kFull;
  stats_.requeried = requery;
  return OuterCover::kPartial;
}

void NeighborList::requery_outer(const State& st, double rc_outer) {
  // The outer list's invariant: a pair not in it is rc_outer or more apart in the reference
  // configuration (outer_pos_, outer_axis_: each rod's pose when it was last queried). The rods
  // marked in requery_ take their current pose as reference, and all their pairs are replaced by
  // those now within rc_outer of it (found on a grid of every rod's reference pose). Rods not
  // re-queried moved at most margin / 4 from their reference, the others not at all, so two
  // rods together moved at most margin / 2: the list covers again, and the next update is due
  // only when some rod has moved margin / 2.
  const std::size_t n = st.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (!requery_[i]) continue;
    ob_[i] = 0.0;
    outer_pos_[i] = st.pos[i];
    outer_axis_[i] = ref_axis_[i];
  }
  // The new pairs' distances are of reference poses, which the refilter does not use.
  grid_build(st.box, st.shape.length, n, outer_pos_.data(), outer_axis_.data(), rc_outer, requery_.data(),
             new_pairs_, new_dist2_);
  // Merge: the old pairs of rods not re-queried, with their distance bounds, and the new pairs
  // (both sorted, disjoint), whose bound -inf makes the refilter compute them.
  const bool bounds = outer_lb_.size() == outer_pairs_.size();
  merged_.clear();
  merged_lb_.clear();
  std::size_t b = 0;
  const auto take_new = [&] {
    merged_.push_back(new_pairs_[b++]);
    merged_lb_.push_back(-std::numeric_limits<double>::infinity());
  };
  for (std::size_t q = 0; q < outer_pairs_.size(); ++q) {
    const auto& p = outer_pairs_[q];
    if (requery_[p.first] || requery_[p.second]) continue;
    while (b < new_pairs_.size() && new_pairs_[b] < p) take_new();
    merged_.push_back(p);
    merged_lb_.push_back(bounds ? outer_lb_[q] : -std::numeric_limits<double>::infinity());
  }
  while (b < new_pairs_.size()) take_new();
  outer_pairs_.swap(merged_);
  outer_lb_.swap(merged_lb_);
  outer_dist2_.resize(outer_pairs_.size());  // recomputed by the refilter
}

std::int64_t NeighborList::grid_build(const Box& box, double l, std::size_t n_rods, const Vec3* pos,
                                      const Vec3* axis, double rc, const std::uint8_t* query,
                                      PairVec& out_pairs, std::vector<double>& out_dist2) {
  const double h = 0.5 * l;
  const double rc2 = rc * rc;

  // Default 2 rc: measured fastest region for l = 10..100 (fewer points to bin and scan, while
  // the tube test keeps candidates within ~2x the pairs).
  const double seg_target = seg_len_ > 0 ? seg_len_ : 2.0 * rc;
  const int n_sub = l > 0 ? std::max(1, static_cast<int>(std::ceil(l / seg_target))) : 1;
  const double s = l / n_sub;  // sub-segment length
  const std::size_t n_pts = n_rods * static_cast<std::size_t>(n_sub);
  if (n_pts > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 2))
    throw std::invalid_argument("NeighborList: too many rods x sub-segments for 32-bit indices");
  const int N = static_cast<int>(n_rods);
  // A sub-segment centre of rod j that can matter lies within rc + s/2 of rod i's backbone; it
  // is then within rc + s of one of rod i's sub-segment centres, which sets the cell size.
  // Both bounds carry a slack far above rounding (and far below anything that adds candidates).
  const double eps = 1e-7 * (rc + s) + 1e-9;
  const double tube = rc + 0.5 * s + eps;
  const double tube2 = tube * tube;
  const double cell_min = rc + s + 2.0 * eps;

  // Sub-segment centres (periodic coordinates wrapped into the box).
  pts_.resize(n_pts);
#pragma omp parallel for schedule(static)
  for (int i = 0; i < N; ++i) {
    const Vec3 c = pos[i];
    const Vec3 u = axis[i];
    for (int m = 0; m < n_sub; ++m) {
      Vec3 p = c + (-h + (m + 0.5) * s) * u;
      for (int k = 0; k < 3; ++k)
        if (box.periodic[k]) p[k] = wrap_into(p[k], box.lo[k], box.length(k));
      pts_[static_cast<std::size_t>(i) * n_sub + m] = {p.x, p.y, p.z, i};
    }
  }

  // Grid: periodic axes span the box, open axes the bounding box of the centres.
  Grid g;
  std::array<double, 3> span{0, 0, 0}, lo_open{0, 0, 0}, hi_open{0, 0, 0};
  if (!pts_.empty()) {
    lo_open = {pts_[0].x, pts_[0].y, pts_[0].z};
    hi_open = lo_open;
    for (const Point& e : pts_) {
      lo_open = {std::min(lo_open[0], e.x), std::min(lo_open[1], e.y), std::min(lo_open[2], e.z)};
      hi_open = {std::max(hi_open[0], e.x), std::max(hi_open[1], e.y), std::max(hi_open[2], e.z)};
    }
  }
  for (int k = 0; k < 3; ++k) {
    g.periodic[k] = box.periodic[k];
    g.lo[k] = box.periodic[k] ? box.lo[k] : lo_open[k];
    span[k] = box.periodic[k] ? box.length(k) : hi_open[k] - lo_open[k];
    g.len[k] = box.periodic[k] ? span[k] : 0.0;
    g.n[k] = std::max(1, static_cast<int>(std::min(1e9, std::floor(span[k] / cell_min))));
  }
  // Cap the cell count (dilute or spread-out systems): coarsen the axis with the most cells.
  const double max_cells = std::max(4096.0, 2.0 * static_cast<double>(n_pts));
  while (static_cast<double>(g.n[0]) * g.n[1] * g.n[2] > max_cells) {
    const int k = static_cast<int>(std::max_element(g.n.begin(), g.n.end()) - g.n.begin());
    g.n[k] = std::max(1, static_cast<int>(g.n[k] * 0.8));
  }
  double cell_size = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    g.inv[k] = span[k] > 0 ? g.n[k] / span[k] : 0.0;
    // The cells around one rod's sub-segments span at most l/cs + 4 cells per axis; if that
    // can wrap around a periodic axis, a cell is reachable with two different image shifts and
    // the minimum image is taken explicitly on that axis instead.
    g.mi[k] = g.periodic[k] && g.n[k] * (1.0 - l / span[k]) < 5.0;
    if (span[k] > 0) cell_size = std::min(cell_size, span[k] / g.n[k]);
  }
  const std::size_t n_cells = static_cast<std::size_t>(g.n[0]) * g.n[1] * g.n[2];
  auto cell_of = [&](const Point& e) {
    return static_cast<std::int32_t>(
        (static_cast<std::size_t>(g.coord(2, e.z)) * g.n[1] + g.coord(1, e.y)) * g.n[0] + g.coord(0, e.x));
  };

  // Counting sort of the centres by cell.
  pt_cell_.resize(n_pts);
#pragma omp parallel for schedule(static)
  for (std::size_t p = 0; p < n_pts; ++p) pt_cell_[p] = cell_of(pts_[p]);
  cell_start_.assign(n_cells + 1, 0);
  for (std::size_t p = 0; p < n_pts; ++p) ++cell_start_[pt_cell_[p] + 1];
  for (std::size_t c = 0; c < n_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  binned_.resize(n_pts);
  {
    std::vector<std::int32_t> fill(cell_start_.begin(), cell_start_.end() - 1);
    for (std::size_t p = 0; p < n_pts; ++p) binned_[fill[pt_cell_[p]]++] = pts_[p];
  }

  // Visit rods in Morton order of their middle sub-segment's cell: neighbouring rods then scan
  // the same cells, which stay in cache.
  {
    std::vector<std::pair<std::uint64_t, std::int32_t>> keys(n_rods);
    for (int i = 0; i < N; ++i) {
      const Point& e = pts_[static_cast<std::size_t>(i) * n_sub + n_sub / 2];
      keys[i] = {
          morton3(static_cast<std::uint32_t>(g.coord(0, e.x)), static_cast<std::uint32_t>(g.coord(1, e.y)),
                  static_cast<std::uint32_t>(g.coord(2, e.z))),
          i};
    }
    std::sort(keys.begin(), keys.end());
    order_.resize(n_rods);
    for (int i = 0; i < N; ++i) order_[i] = keys[i].second;
  }

  // The rods to query, in the spatial order: all of them, or those marked in `query`.
  const std::int32_t* visit = order_.data();
  int n_visit = N;
  if (query != nullptr) {
    qrods_.clear();
    for (const std::int32_t i : order_)
      if (query[i]) qrods_.push_back(i);
    visit = qrods_.data();
    n_visit = static_cast<int>(qrods_.size());
  }

  // Narrow phase per rod, in blocks of the spatial order; each block lists its pairs rod by rod.
  constexpr int kBlock = 64;
  const int n_blocks = (n_visit + kBlock - 1) / kBlock;
  if (static_cast<int>(block_pairs_.size()) < n_blocks) {
    block_pairs_.resize(n_blocks);
    block_dist2_.resize(n_blocks);
  }
  if (query == nullptr) pair_offset_.assign(n_rods + 1, 0);
  std::int64_t n_candidates = 0;
  const double Lx = box.length(0), Ly = box.length(1), Lz = box.length(2);

#pragma omp parallel reduction(+ : n_candidates)
  {
    std::vector<std::int32_t> cand(1024);
    std::vector<std::int32_t> seen(n_cells, -1);  // cell already scanned for rod i
    const std::array<bool, 3> mi = g.mi;
#pragma omp for schedule(dynamic, 1)
    for (int b = 0; b < n_blocks; ++b) {
      PairVec& out = block_pairs_[b];
      std::vector<double>& out_d2 = block_dist2_[b];
      out.clear();
      out_d2.clear();
      const int k_end = std::min(n_visit, (b + 1) * kBlock);
      for (int k = b * kBlock; k < k_end; ++k) {
        const int i = visit[k];
        const Vec3 ci = pos[i], ui = axis[i];
        // All rods: keep partners j > i (each pair once). Queried rods: every j != i.
        const std::int32_t j_above = query != nullptr ? -1 : i;
        std::size_t n_cand = 0;
        // Scan every cell next to one of rod i's sub-segments once, keeping the points of the
        // partners that lie within `tube` of rod i's backbone.
        for (int m = 0; m < n_sub; ++m) {
          const std::size_t p = static_cast<std::size_t>(i) * n_sub + m;
          const Point& a = pts_[p];
          const double off = -h + (m + 0.5) * s;  // a = ci + off ui, up to periodic wrapping
          const int c = pt_cell_[p];
          const int cx = c % g.n[0], cy = (c / g.n[0]) % g.n[1], cz = c / (g.n[0] * g.n[1]);
          const AxisNeighbors nx = g.neighbors(0, cx), ny = g.neighbors(1, cy), nz = g.neighbors(2, cz);
          // r = (point + shift) - a + off ui is the point relative to ci; on g.mi axes take the
          // minimum image of (point - ci) instead (unique there since L >= 2 (l + rc)).
          const double bx = off * ui.x - a.x, by = off * ui.y - a.y, bz = off * ui.z - a.z;
          for (int iz = 0; iz < nz.n; ++iz) {
            const double oz = mi[2] ? -ci.z : nz.shift[iz] + bz;
            for (int iy = 0; iy < ny.n; ++iy) {
              const double oy = mi[1] ? -ci.y : ny.shift[iy] + by;
              const std::size_t row = (static_cast<std::size_t>(nz.cell[iz]) * g.n[1] + ny.cell[iy]) * g.n[0];
              for (int ix = 0; ix < nx.n; ++ix) {
                const std::size_t cell = row + nx.cell[ix];
                if (seen[cell] == i) continue;
                seen[cell] = i;
                const double ox = mi[0] ? -ci.x : nx.shift[ix] + bx;
                const Point* e = binned_.data() + cell_start_[cell];
                const Point* e_end = binned_.data() + cell_start_[cell + 1];
                const std::size_t need = n_cand + static_cast<std::size_t>(e_end - e);
                if (cand.size() < need) cand.resize(2 * need);
                std::int32_t* const buf = cand.data();
                for (; e != e_end; ++e) {  // branch-free: store always, keep when it passes
                  double rx = e->x + ox, ry = e->y + oy, rz = e->z + oz;
                  if (mi[0]) rx -= Lx * nearest_int(rx / Lx);
                  if (mi[1]) ry -= Ly * nearest_int(ry / Ly);
                  if (mi[2]) rz -= Lz * nearest_int(rz / Lz);
                  const double t = std::clamp(rx * ui.x + ry * ui.y + rz * ui.z, -h, h);
                  rx -= t * ui.x;
                  ry -= t * ui.y;
                  rz -= t * ui.z;
                  buf[n_cand] = e->rod;
                  n_cand += static_cast<std::size_t>((e->rod > j_above) & (e->rod != i) &
                                                     (rx * rx + ry * ry + rz * rz < tube2));
                }
              }
            }
          }
        }
        std::sort(cand.begin(), cand.begin() + n_cand);
        const auto c_end = std::unique(cand.begin(), cand.begin() + n_cand);
        n_candidates += c_end - cand.begin();
        const std::size_t before = out.size();
        for (auto it = cand.begin(); it != c_end; ++it) {
          const std::int32_t j = *it;
          if (j < i) {  // queried rods only: the pair as (j, i), unless j's own query lists it
            if (query[j]) continue;
            if (const double r2 = backbone_dist2(box, pos[j], axis[j], ci, ui, h); r2 < rc2) {
              out.emplace_back(j, i);
              out_d2.push_back(r2);
            }
          } else if (const double r2 = backbone_dist2(box, ci, ui, pos[j], axis[j], h); r2 < rc2) {
            out.emplace_back(i, j);
            out_d2.push_back(r2);
          }
        }
        if (query == nullptr) pair_offset_[i + 1] = static_cast<std::int64_t>(out.size() - before);
      }
    }
  }

  stats_.n_sub = n_sub;
  stats_.cells = g.n;
  stats_.cell_size = cell_size;
  if (query != nullptr) {  // the queried rods' pairs, few: sorted as a whole
    sorted_.clear();
    for (int b = 0; b < n_blocks; ++b)
      for (std::size_t q = 0; q < block_pairs_[b].size(); ++q)
        sorted_.push_back({block_pairs_[b][q], block_dist2_[b][q]});
    std::sort(sorted_.begin(), sorted_.end());
    out_pairs.resize(sorted_.size());
    out_dist2.resize(sorted_.size());
    for (std::size_t q = 0; q < sorted_.size(); ++q) {
      out_pairs[q] = sorted_[q].first;
      out_dist2[q] = sorted_[q].second;
    }
    return n_candidates;
  }
  // Each rod's pairs are sorted by j and contiguous in its block: place them at the rod's offset.
  for (std::size_t i = 0; i < n_rods; ++i) pair_offset_[i + 1] += pair_offset_[i];
  const std::size_t n_pairs = static_cast<std::size_t>(pair_offset_[n_rods]);
  resize_with_slack(out_pairs, n_pairs);
  resize_with_slack(out_dist2, n_pairs);
#pragma omp parallel for schedule(static)
  for (int b = 0; b < n_blocks; ++b) {
    const PairVec& v = block_pairs_[b];
    const std::vector<double>& v_d2 = block_dist2_[b];
    std::size_t q = 0;
    while (q < v.size()) {
      const std::int32_t i = v[q].first;
      std::int64_t dst = pair_offset_[i];
      for (; q < v.size() && v[q].first == i; ++q) {
        out_pairs[dst] = v[q];
        out_dist2[dst++] = v_d2[q];
      }
    }
  }
  return n_candidates;
}

bool NeighborList::covers_moved(std::size_t n, const double* disp, const std::int32_t* perm,
                                const std::int32_t* rank) {
  if (!built_ || n != ref_pos_.size() || n == 0) return false;
  const double limit = rebuild_limit();
  const bool outer = outer_valid_ && ob_.size() == n && keep_.size() == outer_pairs_.size();
  // e = movement since the outer reference (ob, 0 without an outer list) plus since the build: a
  // pair beyond the outer list was rc + margin apart in the outer references (without one: not
  // listed, so rc apart at the build) and is now at least that less e_i + e_j apart. The two
  // largest e bound every such pair.
  double e1 = 0, e2 = 0;
  fast_k_.clear();
  for (std::size_t k = 0; k < n; ++k) {
    const double dk = disp[k];
    if (!(dk <= limit)) {
      if (std::isnan(dk)) return false;
      fast_k_.push_back(static_cast<std::int32_t>(k));
    }
    const double e = outer ? ob_[static_cast<std::size_t>(perm[k])] + dk : dk;
    if (e > e2) {
      e2 = e > e1 ? e1 : e;
      e1 = e > e1 ? e : e1;
    }
  }
  if (fast_k_.empty()) return true;
  if (8 * fast_k_.size() > n) return false;  // a rebuild is about as cheap, and the bounds stay loose
  const double room = skin_ + (outer ? outer_used_ : 0.0);
  if (!(e1 + e2 + kBoundMargin <= room)) {
    ++stats_.refused_far;
    return false;
  }
  if (!outer) {  // every pair off the list is of the kind above
    ++stats_.deferred;
    return true;
  }
  // Rod i's outer pairs: the run of the sorted outer list whose first rod is i, and those whose
  // second rod is i, indexed by second_off_/second_q_. That index changes only with the outer
  // pairs (a full build or a re-query), not at a refilter, so it is rebuilt only then.
  const std::size_t no = outer_pairs_.size();
  if (second_version_ != outer_version_ || second_off_.size() != n + 1) {
    second_off_.assign(n + 1, 0);
    for (std::size_t q = 0; q < no; ++q) ++second_off_[outer_pairs_[q].second + 1];
    for (std::size_t i = 0; i < n; ++i) second_off_[i + 1] += second_off_[i];
    resize_with_slack(second_q_, no);
    fill_.assign(second_off_.begin(), second_off_.end() - 1);
    for (std::size_t q = 0; q < no; ++q)
      second_q_[fill_[outer_pairs_[q].second]++] = static_cast<std::int32_t>(q);
    second_version_ = outer_version_;
  }
  // Each unlisted outer pair of a rod past skin/2 (the others moved skin/2 at most, so their
  // pairs stay covered by lb >= d + skin): its bound at the build (>= rc) less both movements
  // must stay beyond d.
  const double d = ref_diameter_;
  const auto near = [&](std::size_t q, double dk, std::int32_t j) {
    return !keep_[q] && !(outer_lb_[q] - dk - disp[rank[j]] > d + kBoundMargin);
  };
  for (const std::int32_t k : fast_k_) {
    const std::int32_t i = perm[k];
    const double dk = disp[k];
    bool hit = false;
    const auto first =
        std::lower_bound(outer_pairs_.begin(), outer_pairs_.end(), std::make_pair(i, std::int32_t{-1}));
    for (auto it = first; !hit && it != outer_pairs_.end() && it->first == i; ++it)
      hit = near(static_cast<std::size_t>(it - outer_pairs_.begin()), dk, it->second);
    for (std::int32_t e = second_off_[i]; !hit && e < second_off_[i + 1]; ++e) {
      const auto q = static_cast<std::size_t>(second_q_[e]);
      hit = near(q, dk, outer_pairs_[q].first);
    }
    if (hit) {
      ++stats_.refused_near;
      return false;
    }
  }
  ++stats_.deferred;
  return true;
}

bool NeighborList::reference_valid(const State& st) const {
  if (!built_ || st.size() != ref_pos_.size()) return false;
  const Box& b = st.box;
  if (!(b.lo == ref_box_.lo) || !(b.hi == ref_box_.hi) || b.periodic != ref_box_.periodic) return false;
  return st.shape.length == ref_length_ && st.shape.diameter == ref_diameter_;
}

bool NeighborList::needs_rebuild(const State& st) const {
  if (!reference_valid(st)) return true;
  const std::size_t n = st.size();
  const Box& b = st.box;
  const double h = 0.5 * st.shape.length;
  const double limit = rebuild_limit();
  const long long N = static_cast<long long>(n);
  bool moved = false;
#pragma omp parallel for schedule(static) reduction(|| : moved) if (N > 4096)
  for (long long i = 0; i < N; ++i) {
    const Vec3 dr = b.minimum_image(st.pos[i] - ref_pos_[i]);
    const Vec3 du = st.axis(i) - ref_axis_[i];
    // Not "<=": a NaN displacement must also trigger a rebuild.
    if (!(backbone_displacement(dr, du, h) <= limit)) moved = true;
  }
  return moved;
}

std::vector<std::pair<std::int32_t, std::int32_t>> brute_force_pairs(const State& st, double cutoff) {
  const int N = static_cast<int>(st.size());
  const double h = 0.5 * st.shape.length;
  const double rc2 = cutoff * cutoff;
  std::vector<Vec3> u(st.size());
  for (int i = 0; i < N; ++i) u[i] = st.axis(i);
  PairVec out;
  for (int i = 0; i < N; ++i)
    for (int j = i + 1; j < N; ++j)
      if (backbone_dist2(st.box, st.pos[i], u[i], st.pos[j], u[j], h) < rc2) out.emplace_back(i, j);
  return out;
}

}  // namespace rodpile
