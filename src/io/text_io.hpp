#pragma once
// Internal helpers shared by the text formats (dumps, contact dumps, VTK): plain or gzip output
// chosen by the ".gz" suffix, a line reader that takes either transparently, exact number
// formatting and parsing, error messages that name file and line, and the LAMMPS-style frame
// header (TIME, TIMESTEP, NUMBER OF ..., BOX BOUNDS) that dumps and contact dumps share.
#include <cstdint>
#include <cstdio>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "core/box.hpp"

namespace rodpile::io {

/// A file that cannot be read as what it should be (a dump, a contact dump, a checkpoint); the
/// message names the file and, for text, the line.
struct FormatError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

}  // namespace rodpile::io

namespace rodpile::io::detail {

bool has_gz_suffix(const std::string& path);

/// Sequential text output to a plain file, or through zlib when the path ends in ".gz".
class TextWriter {
 public:
  enum class Mode { Truncate, Append };
  TextWriter(const std::string& path, Mode mode);
  ~TextWriter();
  TextWriter(const TextWriter&) = delete;
  TextWriter& operator=(const TextWriter&) = delete;

  void write(std::string_view text);
  /// Push buffered data to the OS (for gzip: a sync flush, so readers see complete frames).
  void flush();
  void close();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  std::FILE* file_ = nullptr;
  void* gz_ = nullptr;  // gzFile, kept opaque to keep zlib.h out of this header
};

/// Line-by-line input through zlib's gz* functions, which read plain files unchanged.
class LineReader {
 public:
  explicit LineReader(const std::string& path);
  ~LineReader();
  LineReader(const LineReader&) = delete;
  LineReader& operator=(const LineReader&) = delete;

  /// Next line without the trailing newline (and without '\r'); false at end of file.
  bool next(std::string& line);
  /// Re-deliver `line` on the next call of next() (one line of look-ahead).
  void push_back(std::string line);
  /// Number of the line most recently returned (1-based).
  std::size_t line_number() const { return line_no_; }
  const std::string& path() const { return path_; }

  /// "path:line: message".
  [[noreturn]] void fail(const std::string& message) const;

 private:
  std::string path_;
  void* gz_ = nullptr;
  std::size_t line_no_ = 0;
  bool have_pushed_ = false;
  std::string pushed_;
  std::vector<char> buf_;
};

/// Writes `text` to `path` (plain, or gzip for ".gz"), replacing the file.
void write_text_file(const std::string& path, std::string_view text);

/// The file behind a trajectory writer (DumpWriter, ContactDumpWriter): whole frames, each flushed
/// once written, so that a reader (or OVITO) of a running simulation sees complete frames only.
class FrameFile {
 public:
  /// append: continue an existing file (e.g. after a restart); else start a new one.
  FrameFile(const std::string& path, bool append);
  void write_frame(std::string_view frame);
  void close() { out_.close(); }
  const std::string& path() const { return out_.path(); }

 private:
  TextWriter out_;
};

/// Appends the frame header items that our dumps and contact dumps share: ITEM: TIME,
/// ITEM: TIMESTEP, `count_item` ("ITEM: NUMBER OF ATOMS" / "... ENTRIES") with `count`, and
/// ITEM: BOX BOUNDS with pp/ff flags and the "lo hi" lines, reals with 17 digits.
void append_frame_header(std::string& out, double time, std::int64_t step, std::string_view count_item,
                         std::size_t count, const Box& box);

/// The items of a LAMMPS-style frame header that our dumps (ATOMS) and contact dumps (ENTRIES)
/// share, as read by read_frame_header.
struct FrameHeader {
  std::int64_t step = 0;             ///< ITEM: TIMESTEP (required)
  double time = 0.0;                 ///< ITEM: TIME [tau] (optional, 0 when absent)
  std::int64_t count = 0;            ///< rows of the section: ITEM: NUMBER OF ... (required)
  std::optional<Box> box;            ///< ITEM: BOX BOUNDS (flags and "lo hi" lines), when present
  std::vector<std::string> columns;  ///< names on the section line, in file order
};

/// What distinguishes one header layout from the other.
struct FrameHeaderFormat {
  std::string_view section;           ///< the line that ends the header: "ITEM: ATOMS", "ITEM: ENTRIES"
  std::string_view count_item;        ///< "ITEM: NUMBER OF ATOMS", "ITEM: NUMBER OF ENTRIES"
  bool any_count_item = false;        ///< take any "ITEM: NUMBER OF ..." line as the count item
  std::string_view count_noun;        ///< in "expected a non-negative <noun> count"
  bool require_box = true;            ///< the section before ITEM: BOX BOUNDS is an error
  bool repeated_timestep_ok = false;  ///< a second ITEM: TIMESTEP replaces the first (else an error)
};

/// Handler of an ITEM line read_frame_header does not know itself (e.g. ITEM: RODPILE SHAPE):
/// returns true when it took the item (and read its value lines from the reader), false to have
/// the item's lines skipped up to the next ITEM.
using ExtraItem = std::function<bool(std::string_view item_line)>;

/// Reads header items up to and including the section line of `fmt`, skipping blank lines and
/// unknown items (e.g. ITEM: UNITS). False when the file ends before any item of a new frame;
/// malformed input fails with "path:line: what was expected".
bool read_frame_header(LineReader& in, const FrameHeaderFormat& fmt, FrameHeader& out,
                       const ExtraItem& extra = {});

/// Reads the value line of a one-line ITEM into `line` and returns it trimmed; fails at end of file.
std::string_view read_value_line(LineReader& in, std::string& line, std::string_view item);

/// After a frame's n rows: the next non-blank line, if any, must start a new frame ("ITEM:"), else
/// the frame has more rows than its count item (`count_item`) says; fails naming the line.
void expect_frame_end(LineReader& in, std::string& line, std::string_view count_item, std::size_t n);

/// Whitespace-separated tokens (views into `line`).
std::vector<std::string_view> split_ws(std::string_view line);
std::string_view trim(std::string_view s);
bool starts_with(std::string_view s, std::string_view prefix);

/// Exact parsing of a whole token; false on any trailing garbage or overflow.
bool parse_double(std::string_view tok, double& out);
bool parse_int64(std::string_view tok, std::int64_t& out);

/// Append `v` with 17 significant digits (the %.17g format): parsing it back gives the same bits.
void append_double(std::string& out, double v);
void append_int(std::string& out, std::int64_t v);

}  // namespace rodpile::io::detail
