#pragma once
// The pair loop's contacts, four at a time. The loop (Simulation::compute_forces) fills a
// PairBatch with the listed pairs that survive its cheap rejects, eval_pair_batch computes
// geometry and law for four pairs per instruction, and the loop stores the results. Every lane
// gives the same bits as the scalar pair::eval_pair (tests/test_pair_batch.cpp); lanes the
// kernel does not handle (near-parallel axes, crossing backbones) are marked `special` and the
// loop evaluates them with eval_pair instead.
#include <cstdint>

#include "engine/pair_eval.hpp"

namespace rodpile::pair {

/// Structure-of-arrays staging area for up to kCap pairs. Inputs are the two rods' records and
/// their minimum-image separation; outputs are valid for lanes with touching && !special.
struct PairBatch {
  static constexpr int kCap = 64;  ///< lanes per flush, a multiple of simd::kLanes (~20 kB in all)
  int m = 0;                       ///< lanes filled
  std::int32_t q[kCap];            ///< the caller's pair index of each lane
  // Inputs: centre, axis, velocity, angular velocity of i; axis, velocity, angular velocity of j;
  // dcom = mi(x_i - x_j); the spring xi (advanced in place for touching lanes).
  alignas(32) double ax[3][kCap], au[3][kCap], av[3][kCap], aw[3][kCap];
  alignas(32) double bu[3][kCap], bv[3][kCap], bw[3][kCap], dcom[3][kCap];
  alignas(32) double xi[3][kCap];
  // Outputs: the force on i, the torques on i and j, the overlap, and per-lane flags (-1 / 0).
  alignas(32) double f[3][kCap], ti[3][kCap], tj[3][kCap], overlap[kCap];
  alignas(32) std::int64_t touching[kCap], special[kCap], sliding[kCap];

  bool full() const { return m == kCap; }
  /// Append one pair (a, b its rods' records).
  void push(std::int32_t pair, const RodKin& a, const RodKin& b, const Vec3& dc, const Vec3& spring) {
    stage(pair, a, b, dc, spring);
    ++m;
  }
  /// Write lane m without taking it: the caller adds 1 to m to keep it (branch-free compaction).
  /// Needs m < kCap.
  void stage(std::int32_t pair, const RodKin& a, const RodKin& b, const Vec3& dc, const Vec3& spring) {
    q[m] = pair;
    put(ax, a.x);
    put(au, a.u);
    put(av, a.v);
    put(aw, a.w);
    put(bu, b.u);
    put(bv, b.v);
    put(bw, b.w);
    put(dcom, dc);
    put(xi, spring);
  }

 private:
  void put(double (&arr)[3][kCap], const Vec3& v) {
    arr[0][m] = v.x;
    arr[1][m] = v.y;
    arr[2][m] = v.z;
  }
};

/// Instruction sets the kernel is compiled for. Both give the same bits.
enum class BatchIsa { kBaseline, kAvx2 };
bool batch_isa_available(BatchIsa isa);
/// The one the engine uses: AVX2 where the CPU has it, unless the environment variable
/// RODPILE_ISA=baseline asks for the baseline (SSE2 on x86-64), e.g. to compare the two.
BatchIsa batch_isa();
const char* batch_isa_name(BatchIsa isa);

/// Geometry and law of lanes [0, b.m) (the last group of four padded internally): per lane the
/// same as eval_pair(a, b, dcom, h, d, p, xi, dt) of pair_eval.hpp, for pairs whose centres are
/// closer than l + d (the caller's cheap reject). isa must be available.
void eval_pair_batch(PairBatch& b, const ContactParams& p, double h, double d, double dt,
                     BatchIsa isa = batch_isa());

}  // namespace rodpile::pair
