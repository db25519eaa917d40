#pragma once
// Everything needed to continue a run bitwise identically (see docs/checkpoints.md).
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "core/state.hpp"

namespace rodpile {

struct PairHistory {
  std::int64_t id_i = 0, id_j = 0;  ///< stable ids, id_i < id_j
  Vec3 xi;                          ///< tangential spring [d]
  double slip = 0;                  ///< slip accumulated in the current window [d] (section PSLP)
  /// State bits of the last force evaluation (pair::state_bits; section PFLG; 0: not recorded,
  /// then recomputed on restore), so that outputs redone at the checkpoint's step match.
  std::uint8_t flags = 0;
};

/// One end cap's contact with a wall (the floor or another; the name is the older one).
struct FloorHistory {
  std::int64_t id = 0;     ///< rod id
  int cap = 0;             ///< 0: end at s = -l/2, 1: end at s = +l/2 (single site 0 for spheres)
  Vec3 xi;                 ///< tangential spring [d]
  double slip = 0;         ///< slip accumulated in the current window [d] (section FSLP)
  std::uint8_t flags = 0;  ///< bit 0 sliding, 1 spring at cap, 2 opening, 7 recorded (section FFLG)
  int wall = 0;            ///< the wall's id (0: the floor; format version 2 on; version 1 wrote 0 there)
};

struct CheckpointData {
  State state;
  std::vector<Vec3> force;   ///< force of the last evaluation (velocity Verlet needs it) [k_n d]
  std::vector<Vec3> torque;  ///< torque of the last evaluation [k_n d^2]
  std::vector<PairHistory> pair_history;
  std::vector<FloorHistory> floor_history;
  std::vector<std::uint64_t> rng_state;   ///< opaque generator words
  std::string config_toml;                ///< resolved config the run was started with
  int stage_index = 0;                    ///< index into the run's stage list
  std::int64_t stage_step = 0;            ///< steps done inside that stage
  std::map<std::string, double> scalars;  ///< stage bookkeeping (floor z, rest timers, ...)
};

}  // namespace rodpile
