#pragma once
// Contact lists as LAMMPS "dump local"-style text (the layout OVITO's LAMMPS dump local reader
// takes). One frame:
//   ITEM: TIME / ITEM: TIMESTEP / ITEM: NUMBER OF ENTRIES / ITEM: BOX BOUNDS pp pp ff
//   ITEM: ENTRIES id_i id_j cap pointx pointy pointz normalx normaly normalz overlap s_i s_j
//                 fnx fny fnz ftx fty ftz xix xiy xiz sliding end_i end_j spring_cap opening slip
//   (dumps written before spring_cap, opening and slip existed read with those false / 0)
// Reals use 17 significant digits (exact round trip); booleans are 0/1; a ".gz" path is gzipped.
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/box.hpp"
#include "core/contact_record.hpp"

namespace rodpile::io {

struct ContactFrame {
  std::int64_t step = 0;
  double time = 0.0;
  Box box;
  ContactList contacts;
};

const std::vector<std::string>& contact_dump_columns();
std::string format_contacts_frame(const ContactFrame& frame);

/// Single frame, replacing `path`.
void write_contacts_dump(const std::string& path, const ContactFrame& frame);

/// Many frames in one file; Mode::Append continues an existing file.
class ContactDumpWriter {
 public:
  enum class Mode { Truncate, Append };
  explicit ContactDumpWriter(const std::string& path, Mode mode = Mode::Truncate);
  ~ContactDumpWriter();
  ContactDumpWriter(const ContactDumpWriter&) = delete;
  ContactDumpWriter& operator=(const ContactDumpWriter&) = delete;
  void write(const ContactFrame& frame);
  void close();
  std::size_t frames_written() const { return frames_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t frames_ = 0;
};

/// Reads frames back. Columns are found by name (any order); id_i and id_j are required, absent
/// optional columns keep ContactRecord's defaults, unknown columns are ignored.
class ContactDumpReader {
 public:
  explicit ContactDumpReader(const std::string& path);
  ~ContactDumpReader();
  ContactDumpReader(const ContactDumpReader&) = delete;
  ContactDumpReader& operator=(const ContactDumpReader&) = delete;
  /// False (and `out` untouched) at the end of the file.
  bool next(ContactFrame& out);
  std::size_t frame_index() const { return frame_; }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::size_t frame_ = 0;
};

ContactFrame read_contacts_dump(const std::string& path, std::size_t frame = 0);
std::vector<ContactFrame> read_contacts_dump_all(const std::string& path);

}  // namespace rodpile::io
