#pragma once
// The preparation protocols of step 1 (Paper, Procedure): a random, isotropic, overlap-free packing
// at phi0 in a fully periodic box, frictionless, without gravity or floor.
//
//  - compress (default): random sequential addition (RSA) of non-overlapping rods in a box
//    expanded to a dilute phi_start, then affine compression of box and centres in small relative
//    steps, each followed by a FIRE minimisation that removes the overlaps the step made. An affine
//    step of relative size e moves the line-line distance of two crossing rods by e times that
//    distance (< d), so it creates overlaps below e d and no crossings: the minimiser never meets
//    the interlocked deep crossings of a random placement. Above the protocol's jamming density the
//    overlaps cannot be removed; the compression still goes on to phi0 and ends in a jammed state
//    with its residual overlaps (the paper: overlaps removed "as much as possible").
//  - inflate: uniform random placement at phi0, rods inflated from grow_start d to d in grow_stages
//    minimised stages, then a final minimisation (the protocol of earlier versions).
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "core/state.hpp"
#include "engine/simulation.hpp"

namespace rodpile {

/// Random sequential addition: N rods inserted one after another at uniform random centres in
/// [0,lx)x[0,ly)x[0,lz) with isotropic axes; a trial that comes closer than d to a rod already
/// placed (backbone distance, minimum image) is drawn again. At rest, ids 0..N-1, fully periodic.
/// Deterministic for a seed. Throws std::runtime_error when one rod needs more than
/// max_trials_per_rod trials (phi is then above what RSA can reach; lower prepare.phi_start).
State rsa_rods(std::int64_t n, double lx, double ly, double lz, const RodShape& shape, std::uint64_t seed,
               std::int64_t max_trials_per_rod = 1000000, std::int64_t* trials = nullptr);

/// The pour of the tube-lift experiment: random sequential addition of N rods wholly inside a
/// vertical cylinder of the given radius and height (both caps: r + d/2 <= radius, d/2 <= z <=
/// height - d/2), isotropic axes, at rest. The box is [0, 2 D]^2 x [0, 2 height] (D = 2 radius,
/// the cylinder's axis through (D, D)) and still periodic, which is room enough for the minimum
/// image to be the true separation; the settle stage opens it. Deterministic for a seed.
State rsa_in_cylinder(std::int64_t n, double radius, double height, const RodShape& shape, std::uint64_t seed,
                      std::int64_t max_trials_per_rod = 1000000, std::int64_t* trials = nullptr);

/// Smallest backbone distance minus d over all pairs (minimum image), brute force O(N^2) with a
/// cell grid; negative = the deepest overlap [d]. For tests and the prepare report.
double smallest_gap(const State& st);

/// Why a minimisation ended (the first criterion met, checked in this order).
const char* stop_name(MinimizeStop s);

struct CompressSettings {
  double phi_target = 0.1;  ///< phi0 [-]
  double growth = 0.02;     ///< relative increase of phi per compression step [-]
  MinimizeParams step;      ///< each intermediate minimisation
  MinimizeParams final_;    ///< the minimisation at phi_target
  /// Box edges at phi_target [d]; the last step scales each axis onto them exactly (so the box
  /// is the configured one to the last bit). All zero: the last step scales like the others.
  Vec3 target_lengths{0, 0, 0};
};

struct CompressStepResult {
  double phi = 0;
  MinimizeResult r;
};

/// Where a compression stands before one of its FIRE iterations: with the state and FireState,
/// all compress_to needs to go on bitwise (a checkpoint inside the prepare stage).
struct CompressProgress {
  double phi = 0;               ///< the packing fraction of the step being minimised [-]
  bool last = false;            ///< that step is the one at phi_target
  double phi_jam = 0;           ///< CompressReport::phi_jam so far [-]
  std::int64_t fire_steps = 0;  ///< FIRE iterations of the steps finished before it
  std::int64_t steps_done = 0;  ///< compression steps finished before it
};

struct CompressReport {
  /// One per compression step run by this call (a call that went on from a CompressProgress
  /// holds only those after it); the last is at phi_target.
  std::vector<CompressStepResult> steps;
  std::int64_t step_count = 0;  ///< compression steps of the whole compression, resumed or not
  /// First phi at which a step's minimisation did not bring the largest overlap down to its
  /// max_overlap (the protocol's jamming density for this packing); 0 when none did [-].
  double phi_jam = 0;
  std::int64_t fire_steps = 0;  ///< over all steps
  MinimizeResult final_;        ///< the last minimisation (at phi_target)
};

/// Compress the periodic state held by `sim` affinely (box and centres about the box's lower
/// corner, axes unchanged) from its current phi to s.phi_target in steps phi <- phi (1 + growth),
/// the last one landing on phi_target, minimising after each; after the first step that cannot
/// remove its overlaps (phi_jam) the next step goes to phi_target directly. `on_step` is called after every
/// step (for logs and progress; it may throw to abort). The box keeps its aspect ratio.
/// `at_boundary`, if set, is called before every FIRE iteration with where the compression stands
/// (for checkpoints; it may throw to stop). `from`: go on from what it reported, for the state
/// `sim` now holds (restored from that moment); the result is bitwise that of the uninterrupted
/// compression.
struct CompressResume {
  CompressProgress where;
  FireState fire;
};
CompressReport compress_to(
    Simulation& sim, const CompressSettings& s,
    const std::function<void(const CompressStepResult&)>& on_step = {},
    const std::function<void(const MinimizeResult&)>& progress = {}, const CompressResume* from = nullptr,
    const std::function<void(const CompressProgress&, const FireState&)>& at_boundary = {});

/// Affine rescaling of a periodic state to packing fraction phi (box and centres about the box's
/// lower corner).
void rescale_to_phi(State& st, double phi);

}  // namespace rodpile
