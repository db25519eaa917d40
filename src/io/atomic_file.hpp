#pragma once
// Crash-safe file replacement: the target either keeps its old content or has the complete new
// content, never a partial write. Used for checkpoints, summary.json and similar small files.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <ostream>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace rodpile::io {

/// An output could not be written (what() names the file and the system's reason): a full disk,
/// a read-only or vanished directory. Every writer of rodpile throws it instead of losing data.
struct WriteError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Write `bytes` to `path` atomically: the data go to a temporary file in the same directory,
/// which is flushed, fsync'ed and then renamed over `path`; finally the directory is fsync'ed so
/// the rename itself is durable. Throws WriteError naming the file on any failure (the
/// temporary file is removed in that case).
void write_file_atomic(const std::string& path, std::span<const std::byte> bytes);
void write_file_atomic(const std::string& path, std::string_view text);
void write_file_atomic(const std::string& path, const std::vector<std::uint8_t>& bytes);

/// Text built by `fill` into memory, then written with write_file_atomic: a stream error while
/// filling or any write, flush or close failure throws WriteError naming the file.
void write_text_atomic(const std::string& path, const std::function<void(std::ostream&)>& fill);

/// Append `text` to `path` (created if missing): every write and the close are checked, and a
/// failure throws WriteError naming the file and the system's reason (a full disk, a
/// read-only file system). For logs that grow line by line (thermo.csv, log.txt).
void append_file(const std::string& path, std::string_view text);

/// Whole file as bytes. Throws std::runtime_error naming the file if it cannot be read.
std::vector<std::uint8_t> read_file_bytes(const std::string& path);

}  // namespace rodpile::io
