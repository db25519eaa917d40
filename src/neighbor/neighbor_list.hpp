#pragma once
// Verlet list of rod pairs whose backbones are closer than d + skin, built with a broad phase
// suited to long thin rods: each backbone is cut into short sub-segments that are binned on a
// cell grid, so the candidates per rod scale with the rod's surface, not with l^3.
#include <array>
#include <cstdint>
#include <utility>
#include <vector>

#include "core/state.hpp"

namespace rodpile {

namespace detail {
/// One binned sub-segment centre of the broad phase, stored next to its rod index.
struct NeighborPoint {
  double x, y, z;
  std::int32_t rod;
};
}  // namespace detail

struct NeighborStats {
  std::int64_t builds = 0;          ///< number of (re)builds so far
  std::int64_t grid_builds = 0;     ///< of which full broad-phase builds (the others refilter the outer list)
  std::int64_t partial_builds = 0;  ///< builds that re-queried a few rods of the outer list, then refiltered
  std::int64_t requeried = 0;       ///< rods re-queried at the last build (0 unless it was partial)
  double candidates_per_rod =
      0;                     ///< pairs tested exactly per rod at the last build (outer pairs when refiltered)
  double pairs_per_rod = 0;  ///< pairs kept (within d + skin) per rod at the last build
  double last_build_seconds = 0;
  // Both "per rod" figures count partners: 2 * (number of distinct pairs) / N.
  std::int64_t candidates = 0;     ///< distinct rod pairs tested exactly at the last build
  std::int64_t n_pairs = 0;        ///< pairs kept at the last build
  std::int64_t bound_skipped = 0;  ///< outer pairs the last refilter passed over by their bound
  std::int64_t deferred = 0;  ///< steps some rod was past skin/2 but covers_moved kept the list (all builds)
  std::int64_t refused_near = 0;  ///< covers_moved refusals: a rod past skin/2 near an unlisted outer partner
  std::int64_t refused_far = 0;   ///< covers_moved refusals: the two largest movements too large for the
                                  ///< pairs beyond the outer list (or, without one, for the skin)
  int n_sub = 1;                  ///< sub-segments per backbone at the last full or partial build
  std::array<int, 3> cells{1, 1, 1};  ///< broad-phase grid at the last full or partial build
  double cell_size = 0;               ///< smallest cell edge of that grid [d]
  double outer_margin = 0;            ///< outer-list margin used at the last build (0: none) [d]
};

class NeighborList {
 public:
  /// skin: extra distance beyond contact [d]; rebuild once any rod tip moved more than skin/2
  /// (update(); the engine defers that with covers_moved while only a few rods did).
  explicit NeighborList(double skin = 0.4) : skin_(skin) {}

  /// Rebuild from scratch. Pairs (i, j) with i < j, sorted, whose backbone distance < d + skin.
  /// Throws std::invalid_argument when a periodic axis is shorter than 2 (l + d + skin).
  void build(const State& st);
  /// True when a rod moved or turned far enough that a contact could be missed: some rod's
  /// backbone_displacement since the build exceeds skin/2.
  bool needs_rebuild(const State& st) const;
  /// The O(1) part of needs_rebuild: a list was built for this box, rod shape and rod count. The
  /// engine then tests the displacements itself, in a pass it makes anyway (see Simulation).
  bool reference_valid(const State& st) const;
  /// The exact test that the skin/2 rule bounds, for when a few rods are past it (in a collapse,
  /// rods sliding off the pile; the others barely move). True when no pair outside the list can
  /// be closer than d now, given each rod's backbone displacement since the build: disp[k] for
  /// rod perm[k] (state index; rank is perm's inverse, n rods) [d]. Pairs of two rods within
  /// skin/2 are covered as before; the unlisted outer pairs of a rod past it are checked
  /// one by one against their distance bounds at the build, and the pairs beyond the outer list
  /// through the two largest movements since the outer references. False (rebuild) for NaN, for
  /// more than an eighth of the rods past skin/2, or when the list was not built for n rods.
  bool covers_moved(std::size_t n, const double* disp, const std::int32_t* perm, const std::int32_t* rank);
  /// Rebuild if needed; returns true when it rebuilt.
  bool update(const State& st) {
    if (!built_ || needs_rebuild(st)) {
      build(st);
      return true;
    }
    return false;
  }
  void invalidate() {
    built_ = false;
    outer_valid_ = false;
  }

  const std::vector<std::pair<std::int32_t, std::int32_t>>& pairs() const { return pairs_; }
  /// Centres and axes at the last build (state order): the configuration pair_dist2() refers to.
  const std::vector<Vec3>& ref_pos() const { return ref_pos_; }
  const std::vector<Vec3>& ref_axis() const { return ref_axis_; }
  /// Squared backbone distance of each listed pair at the build (aligned with pairs()) [d^2].
  const std::vector<double>& pair_dist2() const { return pair_dist2_; }
  /// The rods (state indices) in the Morton order of their centres' cells at the last full build
  /// (of their outer reference poses at a partial one; a refilter keeps it): a spatially coherent
  /// order for the engine's per-rod data.
  const std::vector<std::int32_t>& order() const { return order_; }
  const NeighborStats& stats() const { return stats_; }
  double skin() const { return skin_; }
  /// The rebuild threshold [d]: a rebuild is due once some backbone_displacement exceeds it.
  double rebuild_limit() const { return 0.5 * skin_; }

  /// Target sub-segment length of the broad phase [d]; <= 0 (default) means 2 (d + skin).
  /// Shorter sub-segments give fewer candidates but more binned points and cells to scan.
  /// Takes effect at the next build.
  void set_segment_length(double seg_len) { seg_len_ = seg_len; }
  double segment_length() const { return seg_len_; }

  /// Margin of the outer list [d]; 0 turns it off, < 0 (default) picks it from the rod shape
  /// (outer_margin_for). A build keeps, besides the list, an outer list of the pairs within
  /// d + skin + margin from a full broad phase; later builds only refilter it by exact distance.
  /// Once some backbone has moved margin / 2 from its reference pose, the rods past margin / 4
  /// are re-queried alone (a partial update: in a collapse one rod in thousands triggers it),
  /// or, when they are more than a quarter of all rods, a full build is made. The pairs are the same
  /// either way (the exact set within d + skin); only the cost differs. Periodic axes shorter
  /// than 2 (l + d + skin + margin) fall back to 0. Takes effect at the next build.
  void set_outer_margin(double margin) { outer_margin_ = margin; }
  double outer_margin() const { return outer_margin_; }
  /// The default margin: 3 skin for rods of l >= 10 d, none below. It must exceed the skin to
  /// save anything (a list rebuild is due at skin / 2 of motion, the outer one at margin / 2):
  /// 3 skin cuts the full builds of the real l = 40 collapse to a third, 2.2 s -> 0.8 s of list
  /// builds over its first 30 tau. For spheres the outer list holds pairs within 2.6 d instead
  /// of 1.4 d (6.5x as many) and the list's share of a step rose from 3.5 % to 10 %.
  static double outer_margin_for(double length, double diameter, double skin) {
    return length >= 10.0 * diameter ? 3.0 * skin : 0.0;
  }

 private:
  using PairVec = std::vector<std::pair<std::int32_t, std::int32_t>>;
  /// The broad and narrow phase for n_rods rods of length l with centres pos and axes axis: all pairs closer
  /// than rc, sorted, with their squared distances; or, when query is not null, only the pairs with at least
  /// one rod marked in query (1 = marked). Sets order_ and returns the number of distinct candidates tested
  /// exactly.
  std::int64_t grid_build(const Box& box, double l, std::size_t n_rods, const Vec3* pos, const Vec3* axis,
                          double rc, const std::uint8_t* query, PairVec& out_pairs,
                          std::vector<double>& out_dist2);
  /// Whether the outer list (margin) still holds every pair now within d + skin (kCovers), does
  /// once the rods marked in requery_ are re-queried (kPartial), or needs a full build.
  enum class OuterCover { kCovers, kPartial, kFull };
  OuterCover outer_cover(const State& st, double margin);
  /// Re-query the rods marked in requery_ at their current poses (outer cutoff rc_outer).
  void requery_outer(const State& st, double rc_outer);

  double skin_;
  double seg_len_ = 0;
  double outer_margin_ = -1.0;
  // Outer list: pairs within d + skin + outer_used_ in the reference poses below, and the box,
  // shape and skin of its full build.
  bool outer_valid_ = false;
  PairVec outer_pairs_;
  std::vector<double> outer_dist2_;  // the outer pairs' squared distances at the current build
  // A lower bound of each outer pair's backbone distance in the last build's poses (ref_pos_,
  // ref_axis_) [d]: exact where the refilter computed it, else the previous bound less the two
  // rods' backbone displacements between the builds. A pair whose bound stays beyond d + skin
  // cannot be in the list and is not recomputed: in a pile where a few rods fly, most outer
  // pairs are far from the cutoff and their rods hardly move.
  std::vector<double> outer_lb_;
  std::vector<double> move_;  // each rod's backbone displacement since the previous build [d]
  // Each rod's backbone displacement from its outer reference to this build's pose [d] (covers_moved).
  std::vector<double> ob_;
  // covers_moved's scratch: the rods past skin/2 (internal order), and the outer pairs (indices)
  // by their second rod, built when first needed for a new outer list (outer_version_ counts the
  // changes of outer_pairs_: full builds and re-queries; a refilter keeps the pairs).
  std::vector<std::int32_t> fast_k_, second_off_, second_q_, fill_;
  std::int64_t outer_version_ = 0, second_version_ = -1;
  std::vector<double> merged_lb_;
  std::vector<std::uint8_t> keep_;
  // Each rod's reference pose for the outer list: its pose at the full build or at its last
  // re-query. A pair missing from the outer list is d + skin + margin or more apart in these poses.
  std::vector<Vec3> outer_pos_, outer_axis_;
  std::vector<std::uint8_t> requery_;  // rods to re-query at a partial update
  PairVec new_pairs_, merged_;
  std::vector<double> new_dist2_;
  std::vector<std::int32_t> qrods_;  // the re-queried rods in spatial order
  std::vector<std::pair<std::pair<std::int32_t, std::int32_t>, double>> sorted_;
  Box outer_box_;
  double outer_length_ = 0, outer_diameter_ = 0, outer_skin_ = 0, outer_used_ = 0;
  bool built_ = false;
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs_;
  std::vector<double> pair_dist2_;
  std::vector<Vec3> ref_pos_;   ///< positions at the last build
  std::vector<Vec3> ref_axis_;  ///< axes at the last build
  Box ref_box_;
  double ref_length_ = 0;    ///< shape.length at the last build
  double ref_diameter_ = 0;  ///< shape.diameter at the last build
  NeighborStats stats_;

  // Scratch of the broad phase, kept between builds so rebuilds do not reallocate.
  std::vector<detail::NeighborPoint> pts_;     ///< sub-segment centres, rod-major
  std::vector<detail::NeighborPoint> binned_;  ///< the same, sorted by cell
  std::vector<std::int32_t> pt_cell_;          ///< cell of each entry of pts_
  std::vector<std::int32_t> cell_start_;       ///< first entry of each cell in binned_ (+ end)
  std::vector<std::int32_t> order_;            ///< rods in spatial (Morton) order
  std::vector<std::int64_t> pair_offset_;      ///< where each rod's pairs start in pairs_
  std::vector<std::vector<std::pair<std::int32_t, std::int32_t>>> block_pairs_;
  std::vector<std::vector<double>> block_dist2_;
};

/// Largest displacement of any point of a backbone of half-length h whose centre moved by dx and
/// whose axis changed by du [d]. |dx + s du| is convex in s, so over s in [-h, h] it peaks at a
/// tip: this is exact, and up to ~1.4x tighter than the bound |dx| + h |du|. NaN in, NaN out,
/// except that for h = 0 (a sphere: both "tips" are the centre) du does not enter.
inline double backbone_displacement(const Vec3& dx, const Vec3& du, double h) {
  if (h == 0.0) return norm(dx);  // the value of the general line, one square root instead of two
  const double a = norm(dx + h * du), b = norm(dx - h * du);
  return a < b ? b : a;
}

/// O(N^2) oracle with the same contract as NeighborList::build (tests only).
std::vector<std::pair<std::int32_t, std::int32_t>> brute_force_pairs(const State& st, double cutoff);

}  // namespace rodpile
