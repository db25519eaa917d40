#pragma once
// The engine's error types (every layer above reports through them).
#include <stdexcept>

namespace rodpile {

/// Raised for input that cannot be simulated; the message names the value and the allowed range.
struct InputError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

/// Raised when a run blows up (NaN or an overlap beyond the limit). The simulation's state is
/// reset to the last good backup before this is thrown.
struct BlowUpError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace rodpile
