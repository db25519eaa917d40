#pragma once
// Measured jamming densities of the preparation protocols, for `rodpile check`'s warning and the
// docs (docs/validation.md, "Preparation and jamming"). Each value is the mean over the seeds of
// the highest phi0 that the protocol reaches with the largest overlap <= 1e-3 d, from
// scripts/jamming_curve.py (results/jamming/*.json, periodic cubes of 500-2600 rods).
#include <cmath>
#include <string>

namespace rodpile {

/// phi_J of prepare.protocol `protocol` for backbone length l [d], interpolated linearly in ln l
/// between the measured lengths; above the longest the longest's random-contact number
/// phi v_ex / v_p is kept (phi ~ 1/l for thin rods). NaN (no warning) below the shortest measured
/// length and for an unknown protocol.
double measured_jamming_phi(const std::string& protocol, double length);

}  // namespace rodpile
