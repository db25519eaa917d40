#pragma once
// LAMMPS-style text dumps ("dump custom" layout) of the rod state. OVITO opens them directly and
// maps the columns onto its particle properties; see docs/ovito.md for the mapping and for how
// the shape columns are chosen so that OVITO's spherocylinder shape draws the rods to scale.
//
// One frame:
//   ITEM: TIME                       <- State::time (LAMMPS writes this with dump_modify time yes)
//   ITEM: TIMESTEP                   <- State::step
//   ITEM: NUMBER OF ATOMS
//   ITEM: BOX BOUNDS pp pp ff        <- per axis pp = periodic, ff = fixed, then "lo hi" lines
//   ITEM: RODPILE SHAPE diameter length mass inertia_perp inertia_axial   (one value line)
//   ITEM: ATOMS id type x y z quatw quati quatj quatk shapex shapey shapez vx vy vz
//               omegax omegay omegaz angmomx angmomy angmomz ix iy iz cos2theta
// The RODPILE SHAPE section is ours; OVITO and ASE skip unknown ITEM sections. All reals are
// written with 17 significant digits, so reading a dump back reproduces the State bit for bit.
// A path ending in ".gz" is written and read through zlib.
#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include "core/state.hpp"

namespace rodpile::io {

/// Column names of the ATOMS section, in file order.
const std::vector<std::string>& dump_columns();

/// The text of one frame (header and rows), exactly as the writers put it into the file.
std::string format_dump_frame(const State& s);

/// Write a single-frame dump, replacing `path`.
void write_dump(const std::string& path, const State& s);

/// Trajectory writer: many frames in one file. Mode::Append continues an existing file (e.g. after
/// a restart), Mode::Truncate starts a new one. Each frame is flushed once written, so a reader
/// (or OVITO) sees only complete frames of a running simulation.
class DumpWriter {
 public:
  enum class Mode { Truncate, Append };
  explicit DumpWriter(const std::string& path, Mode mode = Mode::Truncate);
  ~DumpWriter();
  DumpWriter(const DumpWriter&) = delete;
  DumpWriter& operator=(const DumpWriter&) = delete;
  DumpWriter(DumpWriter&&) noexcept;
  DumpWriter& operator=(DumpWriter&&) noexcept;

  void write(const State& s);
  void close();
  std::size_t frames_written() const { return frames_; }
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t frames_ = 0;
};

/// Frame-by-frame reader for our dumps and for any LAMMPS text dump that has at least the
/// columns id x y z (xu yu zu are accepted instead of x y z). Optional columns: quatw quati quatj
/// quatk (missing: axis along z), shapex shapey shapez (diameter = shapex, length = shapez / 2),
/// diameter or radius, vx vy vz, angmomx angmomy angmomz, omegax omegay omegaz (used to derive the
/// angular momentum when angmom is missing), ix iy iz; other columns are ignored. Rows keep the
/// file order. Malformed input raises std::runtime_error "path:line: what was expected".
class DumpReader {
 public:
  /// initial_state: also require every rod inside the box on non-periodic x and y (read_initial_state).
  explicit DumpReader(const std::string& path, bool initial_state = false);
  ~DumpReader();
  DumpReader(const DumpReader&) = delete;
  DumpReader& operator=(const DumpReader&) = delete;

  /// Parse the next frame into `out`; false (and `out` untouched) at the end of the file.
  bool next(State& out);
  /// Skip the next frame without converting its rows; false at the end of the file.
  bool skip();
  /// Index of the frame the next call of next()/skip() will deliver (0-based).
  std::size_t frame_index() const { return frame_; }
  /// ATOMS column names of the frame most recently read.
  const std::vector<std::string>& columns() const { return columns_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t frame_ = 0;
  std::vector<std::string> columns_;
};

/// Frame `frame` (0-based) of a dump; throws if the file has fewer frames.
State read_dump(const std::string& path, std::size_t frame = 0);
/// Every frame of a dump.
std::vector<State> read_dump_all(const std::string& path);
/// The first frame of a dump as the initial state of a run (system.from): read_dump's checks plus
/// every rod inside the box on a non-periodic lateral axis (x, y), where the collapse's walls
/// stand: a rod already beyond them would count as having left from the start. z stays open (the
/// floor is placed under the lowest rod; a settled column extends below its box). Errors name the
/// rod, the line and the bounds.
State read_initial_state(const std::string& path);
/// Number of frames in a dump (rows are skipped, not parsed).
std::size_t count_dump_frames(const std::string& path);

/// cos^2 of the polar angle between the rod axis and the z axis (the dump's colour column).
inline double cos2theta(const Quat& q) {
  const double uz = axis_of(q).z;
  return uz * uz;
}

}  // namespace rodpile::io
