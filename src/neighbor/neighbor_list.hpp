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
  std::int64_t builds = 0;        ///< number of (re)builds so far
  double candidates_per_rod = 0;  ///< broad-phase candidate pairs per rod at the last build
  double pairs_per_rod = 0;       ///< pairs kept (within d + skin) per rod at the last build
  double last_build_seconds = 0;
  // Both "per rod" figures count partners: 2 * (number of distinct pairs) / N.
  std::int64_t candidates = 0;        ///< distinct rod pairs tested exactly at the last build
  std::int64_t n_pairs = 0;           ///< pairs kept at the last build
  int n_sub = 1;                      ///< sub-segments per backbone at the last build
  std::array<int, 3> cells{1, 1, 1};  ///< broad-phase grid at the last build
  double cell_size = 0;               ///< smallest cell edge of that grid [d]
};

class NeighborList {
 public:
  /// skin: extra distance beyond contact [d]; rebuild once any rod tip moved more than skin/2.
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
  /// Rebuild if needed; returns true when it rebuilt.
  bool update(const State& st) {
    if (!built_ || needs_rebuild(st)) {
      build(st);
      return true;
    }
    return false;
  }
  void invalidate() { built_ = false; }

  const std::vector<std::pair<std::int32_t, std::int32_t>>& pairs() const { return pairs_; }
  /// Centres and axes at the last build (state order): the configuration pair_dist2() refers to.
  const std::vector<Vec3>& ref_pos() const { return ref_pos_; }
  const std::vector<Vec3>& ref_axis() const { return ref_axis_; }
  /// Squared backbone distance of each listed pair at the build (aligned with pairs()) [d^2].
  const std::vector<double>& pair_dist2() const { return pair_dist2_; }
  /// The rods (state indices) in the Morton order of their centres' cells at the last build: a
  /// spatially coherent order for the engine's per-rod data.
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

 private:
  double skin_;
  double seg_len_ = 0;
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
/// tip: this is exact, and up to ~1.4x tighter than the bound |dx| + h |du|. NaN in, NaN out.
inline double backbone_displacement(const Vec3& dx, const Vec3& du, double h) {
  const double a = norm(dx + h * du), b = norm(dx - h * du);
  return a < b ? b : a;
}

/// O(N^2) oracle with the same contract as NeighborList::build (tests only).
std::vector<std::pair<std::int32_t, std::int32_t>> brute_force_pairs(const State& st, double cutoff);

}  // namespace rodpile
