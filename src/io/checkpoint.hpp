#pragma once
// Binary, versioned, checksummed checkpoints holding a complete CheckpointData.
//
// Layout (format version 2; all integers and doubles in the writer's native byte order, which the
// endianness marker records; doubles are stored as raw IEEE-754 bits, so a round trip is exact):
//   offset  0  char[12]  magic "RODPILECKPT\0"
//          12  uint32    format version
//          16  uint32    endianness marker 0x01020304
//          20  uint32    number of sections
//          24  uint32    reserved (0)
//          28  uint64    payload length in bytes
//          36  uint32    CRC-32 (zlib) of the payload
//          40  uint32    CRC-32 of header bytes 0..39
//          44  payload:  sections, each  char[4] tag | uint64 length | bytes
// Sections of version 1: META (step, time, stage index/step), BOX_, SHAP (RodShape), RODS (ids,
// positions, quaternions, velocities, angular momenta, images), FORC, TORQ, PHIS (pair
// histories), FHIS (floor histories), RNG_, CONF (config TOML), SCAL (named scalars); since
// 2026-12-21 also PSLP and FSLP (count, then one double per pair / floor history, in their order:
// the slip windows' accumulators; a file without them reads as zero slip) and PFLG and FFLG (count,
// then one byte per pair / floor history: the state bits of the last force evaluation, so that
// outputs redone at the checkpoint's step match; a file without them has them recomputed).
// Readers skip sections with unknown tags, so later writers can add sections without a version bump.
// Version 2 (walls, 2026-12-22): FHIS entries hold the wall id in the int32 after the cap, where
// version 1 wrote 0, so a version-1 file reads as contacts with the floor (wall id 0).
#include <cstdint>
#include <string>
#include <vector>

#include "core/checkpoint_data.hpp"

namespace rodpile::io {

inline constexpr std::uint32_t kCheckpointVersion = 2;

/// Serialise to the byte image described above.
std::vector<std::uint8_t> encode_checkpoint(const CheckpointData& data);
/// Parse a byte image; `name` (usually the file name) appears in every error message. Throws
/// std::runtime_error for a foreign file ("not a rodpile checkpoint"), an unsupported version, a
/// byte-order mismatch, a truncated file, a bad checksum, or inconsistent sections.
CheckpointData decode_checkpoint(const std::vector<std::uint8_t>& bytes, const std::string& name);

/// Write atomically (temporary file in the same directory, fsync, rename).
void write_checkpoint(const std::string& path, const CheckpointData& data);
/// Read and verify; errors name the file.
CheckpointData read_checkpoint(const std::string& path);

}  // namespace rodpile::io
