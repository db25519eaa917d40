#pragma once
// The pair loop's contacts, four at a time. The loop (Simulation::compute_forces) stages the
// listed pairs that survive its cheap rejects in a PairBatch (three indices per pair), and
// eval_pair_batch does the rest for four pairs per instruction: it loads both rods' records
// (vector loads and 4 x 4 transposes), computes geometry and law, and writes each result into
// the engine's arrays (the spring and overlap record, the state flags, the pair's two gather
// entries) with transposed vector stores. Rods on AVX2 take eight pairs per step, as two
// four-lane halves side by side (simd::f64x8), which hides part of the latency of the law's
// chain of divisions and square roots. Every lane gives the same bits as the scalar
// pair::eval_pair (tests/test_pair_batch.cpp); lanes the vector code does not handle
// (near-parallel axes, crossing backbones) are evaluated with eval_pair itself.
#include <cstdint>

#include "engine/pair_eval.hpp"

namespace rodpile::pair {

/// A listed rod pair by internal index. i is the rod with the smaller state index, so a pair is
/// evaluated in the same orientation whatever the internal order.
struct PairIdx {
  std::int32_t i = 0, j = 0;
};

/// Spring and overlap of a listed pair: one aligned 32-byte record, read and written only while
/// the pair is in contact (zero otherwise).
struct alignas(32) PairData {
  Vec3 xi;             ///< tangential spring [d]
  double overlap = 0;  ///< > 0 while in contact [d]
};
static_assert(sizeof(PairData) == 32);

/// Bits of a pair's state byte (PairArrays::pact): in contact; at the Coulomb cap (sliding); the
/// trial spring alone over the cap (kSpringCap; a sliding contact without it has its damping
/// over the cap); f_n <= 0 (kOpening: a separating contact, zero cap).
inline constexpr std::uint8_t kInContact = 1, kSliding = 2, kSpringCap = 4, kOpening = 8;

/// The state byte of a contact in touch.
inline std::uint8_t state_bits(const ContactForce& cf) {
  return static_cast<std::uint8_t>(kInContact | (cf.sliding ? kSliding : 0) |
                                   (cf.spring_cap ? kSpringCap : 0) | (cf.opening ? kOpening : 0));
}

/// One pair's force and torque on one of its rods (the gather sums a rod's entries).
struct GatherEntry {
  Vec3 f, t;  ///< [k_n d], [k_n d^2]
};
static_assert(sizeof(GatherEntry) == 48);

/// The engine's arrays that the kernel reads and writes, all in the internal order.
struct PairArrays {
  const RodKin* kin = nullptr;    ///< rod records (32-byte aligned)
  PairData* pdat = nullptr;       ///< per pair: spring and overlap
  std::uint8_t* pact = nullptr;   ///< per pair: kInContact | kSliding ..., 0 while apart
  const PairIdx* epos = nullptr;  ///< per pair: the positions of its two gather entries in gout
  GatherEntry* gout = nullptr;    ///< gather entries; those of pairs not in contact hold zeros
  double* pslip = nullptr;        ///< per pair: slip accumulated while in contact [d] (ContactForce::slip)
};

/// What a pair that does not touch leaves behind: a zero spring, no flags, zero gather entries.
inline void open_pair(const PairArrays& a, std::int32_t q) {
  if (!a.pact[q]) return;
  a.pdat[q] = PairData{};
  a.pact[q] = 0;
  a.pslip[q] = 0.0;
  a.gout[a.epos[q].i] = a.gout[a.epos[q].j] = GatherEntry{};
}

/// The kernel stores pair q's results into its two gather entries, the j-side one far from the
/// pairs at hand: the pair loop asks for both lines (for writing) when it stages the pair, up
/// to a batch ahead of the stores.
inline void prefetch_entries(const GatherEntry* gout, const PairIdx* epos, std::int32_t q) {
  __builtin_prefetch(&gout[epos[q].j], 1);
  __builtin_prefetch(&gout[epos[q].i], 1);
}

/// Up to kCap staged pairs: pair index and its two rods' internal indices per lane.
struct PairBatch {
  static constexpr int kCap = 64;  ///< lanes per flush, a multiple of 8 (the widest group)
  int m = 0;                       ///< lanes filled
  std::int32_t q[kCap], i[kCap], j[kCap];
  double worst = 0;         ///< largest overlap of the contacts written so far [d] (the caller resets)
  std::int64_t scalar = 0;  ///< lanes evaluated by the scalar eval_pair (near-parallel, crossing)

  bool full() const { return m == kCap; }
  /// Write lane m without taking it: the caller adds 1 to m to keep it (branch-free compaction).
  /// Needs m < kCap.
  void stage(std::int32_t pair, std::int32_t rod_i, std::int32_t rod_j) {
    q[m] = pair;
    i[m] = rod_i;
    j[m] = rod_j;
  }
  void push(std::int32_t pair, std::int32_t rod_i, std::int32_t rod_j) {
    stage(pair, rod_i, rod_j);
    ++m;
  }
};

/// Instruction sets the kernel is compiled for. All give the same bits.
enum class BatchIsa { kBaseline, kAvx2, kAvx512 };
bool batch_isa_available(BatchIsa isa);
/// The one the engine uses: the widest the CPU has (AVX-512 F/DQ/VL/BW, then AVX2), unless the
/// environment variable RODPILE_ISA asks for a narrower one: "avx2", or "baseline" (SSE2 on
/// x86-64), e.g. to compare them.
BatchIsa batch_isa();
const char* batch_isa_name(BatchIsa isa);

/// Listed pairs that survive a reject, in order: pair index and both rods' internal indices.
/// Each array needs room for the pairs filtered plus kFilterSlack (the vector variants store
/// whole groups).
inline constexpr int kFilterSlack = 8;
struct Candidates {
  std::int32_t *q = nullptr, *i = nullptr, *j = nullptr;
  Candidates from(int k) const { return {q + k, i + k, j + k}; }
};

/// The pair loop's exact skip over listed pairs [q0, q1): pair q of rods pij[q] is skipped when
///   gap0[q] > (disp[i] + disp[j]) + margin
/// (its rods cannot touch: Simulation::compute_forces). The pairs not skipped go to cand in
/// order (q, i, j) and their count is returned; a skipped pair still marked in contact is
/// opened (open_pair). The AVX-512 variant does eight pairs per step (gathers of disp, a
/// compress of the survivors), the AVX2 one four (gathers, a table-driven byte shuffle); the
/// baseline is the scalar loop. All give the same candidates.
int skip_filter(const PairArrays& a, const PairIdx* pij, const double* gap0, const double* disp,
                double margin, std::int32_t q0, std::int32_t q1, const Candidates& cand,
                BatchIsa isa = batch_isa());

/// The pair loop's reach test for spheres over candidates c .. nc (from skip_filter): a pair q
/// of rods i, j that is not out_of_reach(mi(kin[i].x - kin[j].x), h, d) is staged in b (q, i, j),
/// in order; one out of reach and still marked in contact is opened. Stops at nc or once b has
/// fewer than kReachGroup free lanes, and returns the next candidate (the caller flushes b and
/// calls again). Also prefetches the partners' records of the candidates ahead, and the pair
/// records and gather entries of the candidates at hand (which the kernel rewrites). The AVX-512
/// variant takes eight candidates per step, AVX2 four (gathers of the centres, a compress of the
/// staged lanes); the baseline is the scalar loop. All stage the same pairs in the same order.
inline constexpr int kReachGroup = 8;
int stage_in_reach(PairBatch& b, const PairArrays& a, const Candidates& cand, int c, int nc,
                   const MinImage& mi, double h, double d, BatchIsa isa = batch_isa());

/// Lanes [0, b.m), each pair q = b.q[k] of rods b.i[k], b.j[k] exactly as
///   e = eval_pair(kin[i], kin[j], h, d, mi, p, pdat[q].xi, dt);
///   touching: pdat[q] = {spring, overlap}, pact[q] = state_bits(e.cf), pslip[q] += e.cf.slip,
///             gout[epos[q].i] = {f, ti}, gout[epos[q].j] = {-f, tj};
///   otherwise open_pair(a, q).
/// Sets b.m to 0 and raises b.worst to the largest overlap written. isa must be available.
void eval_pair_batch(PairBatch& b, const PairArrays& a, const MinImage& mi, const ContactParams& p, double h,
                     double d, double dt, BatchIsa isa = batch_isa());

}  // namespace rodpile::pair
