#include "io/dump.hpp"

#include <array>
#include <cmath>
#include <map>
#include <optional>
#include <stdexcept>
#include <unordered_set>

#include "io/text_io.hpp"

namespace rodpile::io {

using detail::append_double;
using detail::append_int;
using detail::LineReader;
using detail::parse_double;
using detail::parse_int64;
using detail::split_ws;
using detail::starts_with;
using detail::trim;

/// Most rods a state may hold (system.rods' range): checked before anything is allocated.
constexpr std::int64_t kMaxRods = 50000000;

namespace {

constexpr std::string_view kShapeItem = "ITEM: RODPILE SHAPE";
const std::array<std::string, 5> kShapeNames = {"diameter", "length", "mass", "inertia_perp",
                                                "inertia_axial"};

}  // namespace

const std::vector<std::string>& dump_columns() {
  static const std::vector<std::string> cols = {
      "id",      "type",    "x",       "y",  "z",  "quatw", "quati",    "quatj",  "quatk",
      "shapex",  "shapey",  "shapez",  "vx", "vy", "vz",    "omegax",   "omegay", "omegaz",
      "angmomx", "angmomy", "angmomz", "ix", "iy", "iz",    "cos2theta"};
  return cols;
}

std::string format_dump_frame(const State& s) {
  const std::size_t n = s.size();
  std::string o;
  o.reserve(1024 + n * 480);
  detail::append_frame_header(o, s.time, s.step, "ITEM: NUMBER OF ATOMS", n, s.box);
  o += kShapeItem;
  for (const auto& name : kShapeNames) (o += ' ') += name;
  o += '\n';
  const std::array<double, 5> sv = {s.shape.diameter, s.shape.length, s.shape.mass, s.shape.inertia_perp,
                                    s.shape.inertia_axial};
  for (std::size_t k = 0; k < sv.size(); ++k) {
    if (k) o += ' ';
    append_double(o, sv[k]);
  }
  o += "\nITEM: ATOMS";
  for (const auto& c : dump_columns()) (o += ' ') += c;
  o += '\n';

  // OVITO halves shapex/shapey/shapez on import (LAMMPS writes ellipsoid diameters there) and its
  // spherocylinder takes Aspherical Shape = (radius, radius, cylinder length): so the file holds
  // (d, d, 2 l). See docs/ovito.md.
  const double shx = s.shape.diameter;
  const double shz = 2.0 * s.shape.length;
  const auto num = [&o](double v) {
    o += ' ';
    append_double(o, v);
  };
  for (std::size_t i = 0; i < n; ++i) {
    append_int(o, s.id[i]);
    o += " 1";
    num(s.pos[i].x);
    num(s.pos[i].y);
    num(s.pos[i].z);
    num(s.quat[i].w);
    num(s.quat[i].x);
    num(s.quat[i].y);
    num(s.quat[i].z);
    num(shx);
    num(shx);
    num(shz);
    num(s.vel[i].x);
    num(s.vel[i].y);
    num(s.vel[i].z);
    const Vec3 w = s.omega(i);
    num(w.x);
    num(w.y);
    num(w.z);
    num(s.angmom[i].x);
    num(s.angmom[i].y);
    num(s.angmom[i].z);
    for (int k = 0; k < 3; ++k) {
      o += ' ';
      append_int(o, s.image[i][k]);
    }
    num(cos2theta(s.quat[i]));
    o += '\n';
  }
  return o;
}

void write_dump(const std::string& path, const State& s) {
  detail::write_text_file(path, format_dump_frame(s));
}

// ---------------------------------------------------------------------------------------------
// Writer

struct DumpWriter::Impl : detail::FrameFile {
  using FrameFile::FrameFile;
};

DumpWriter::DumpWriter(const std::string& path, Mode mode)
    : impl_(std::make_unique<Impl>(path, mode == Mode::Append)) {}
DumpWriter::~DumpWriter() = default;
DumpWriter::DumpWriter(DumpWriter&&) noexcept = default;
DumpWriter& DumpWriter::operator=(DumpWriter&&) noexcept = default;

void DumpWriter::write(const State& s) {
  if (!impl_) throw std::runtime_error("DumpWriter: write after close");
  impl_->write_frame(format_dump_frame(s));
  ++frames_;
}

void DumpWriter::close() {
  if (impl_) impl_->close();
  impl_.reset();
}

const std::string& DumpWriter::path() const {
  static const std::string closed;
  return impl_ ? impl_->path() : closed;
}

// ---------------------------------------------------------------------------------------------
// Reader

struct DumpReader::Impl {
  LineReader in;
  bool initial_state = false;
  Impl(const std::string& path, bool initial) : in(path), initial_state(initial) {}

  std::string line;

  // Header of the frame being read.
  detail::FrameHeader head;
  std::map<std::string, double> shape_item;

  // Reads header items up to and including "ITEM: ATOMS". Returns the ATOMS column names, or
  // nullopt when the file ends before any item of a new frame.
  std::optional<std::vector<std::string>> read_header() {
    static constexpr detail::FrameHeaderFormat kFormat{
        .section = "ITEM: ATOMS", .count_item = "ITEM: NUMBER OF ATOMS", .count_noun = "atom"};
    shape_item.clear();
    if (!detail::read_frame_header(in, kFormat, head, [this](std::string_view l) { return read_shape(l); }))
      return std::nullopt;
    if (head.columns.empty())
      in.fail("'ITEM: ATOMS' without column names (old-style dumps are not supported)");
    return std::move(head.columns);
  }

  // ITEM: RODPILE SHAPE name... and one line of values.
  bool read_shape(std::string_view l) {
    if (!starts_with(l, kShapeItem)) return false;
    const auto names = split_ws(l.substr(kShapeItem.size()));
    std::vector<std::string> keys(names.begin(), names.end());
    const auto vals = split_ws(detail::read_value_line(in, line, kShapeItem));
    if (vals.size() != keys.size())
      in.fail("expected " + std::to_string(keys.size()) + " shape values, found " +
              std::to_string(vals.size()));
    for (std::size_t k = 0; k < keys.size(); ++k) {
      double v = 0;
      if (!parse_double(vals[k], v))
        in.fail("shape value '" + keys[k] + "': expected a number, found '" + std::string(vals[k]) + "'");
      shape_item[keys[k]] = v;
    }
    return true;
  }

  void skip_rows(std::int64_t n) {
    for (std::int64_t i = 0; i < n; ++i)
      if (!in.next(line))
        in.fail("unexpected end of file: expected " + std::to_string(n) + " atom rows, found " +
                std::to_string(i));
  }

  void read_rows(const std::vector<std::string>& cols, State& s);
};

void DumpReader::Impl::read_rows(const std::vector<std::string>& cols, State& s) {
  const auto find = [&cols](std::string_view name) -> int {
    for (std::size_t k = 0; k < cols.size(); ++k)
      if (cols[k] == name) return static_cast<int>(k);
    return -1;
  };
  const auto find3 = [&](std::string_view a, std::string_view b, std::string_view c) {
    std::array<int, 3> idx = {find(a), find(b), find(c)};
    const int present = (idx[0] >= 0) + (idx[1] >= 0) + (idx[2] >= 0);
    if (present != 0 && present != 3)
      in.fail("incomplete column triple " + std::string(a) + " " + std::string(b) + " " + std::string(c) +
              " in 'ITEM: ATOMS'");
    return idx;
  };

  const int c_id = find("id");
  if (c_id < 0) in.fail("'ITEM: ATOMS' has no 'id' column");
  enum class PosKind { Wrapped, Unwrapped, Scaled };
  PosKind pos_kind = PosKind::Wrapped;
  std::array<int, 3> c_pos = find3("x", "y", "z");
  if (c_pos[0] < 0) {
    c_pos = find3("xu", "yu", "zu");
    pos_kind = PosKind::Unwrapped;
  }
  if (c_pos[0] < 0) {
    c_pos = find3("xs", "ys", "zs");
    pos_kind = PosKind::Scaled;
  }
  if (c_pos[0] < 0) in.fail("'ITEM: ATOMS' has no position columns (x y z, xu yu zu or xs ys zs)");
  std::array<int, 4> c_q = {find("quatw"), find("quati"), find("quatj"), find("quatk")};
  {
    const int present = (c_q[0] >= 0) + (c_q[1] >= 0) + (c_q[2] >= 0) + (c_q[3] >= 0);
    if (present != 0 && present != 4) in.fail("incomplete quaternion columns (need quatw quati quatj quatk)");
  }
  const auto c_shape = find3("shapex", "shapey", "shapez");
  const int c_diam = find("diameter");
  const int c_rad = find("radius");
  const auto c_vel = find3("vx", "vy", "vz");
  const auto c_L = find3("angmomx", "angmomy", "angmomz");
  const auto c_w = find3("omegax", "omegay", "omegaz");
  const auto c_img = find3("ix", "iy", "iz");

  // Before allocating: a state holds 1 .. 5e7 rods (system.rods' range).
  if (head.count < 1) in.fail("'ITEM: NUMBER OF ATOMS' is 0: a state needs at least one rod");
  if (head.count > kMaxRods)
    in.fail("'ITEM: NUMBER OF ATOMS' is " + std::to_string(head.count) + ", above the limit of " +
            std::to_string(kMaxRods) + " rods (system.rods' range)");
  const std::size_t n = static_cast<std::size_t>(head.count);
  s = State{};
  s.box = *head.box;
  s.step = head.step;
  s.time = head.time;
  // Grown as rows arrive, not from the header's count: a count far beyond the rows present must
  // end in "expected n rows, found k", not in allocating for n.
  const bool with_omega = c_L[0] < 0 && c_w[0] >= 0;
  std::vector<Vec3> omega;
  const auto grow = [&](std::size_t i) {
    if (i < s.size()) return;
    const std::size_t m = std::min(n, std::max<std::size_t>(1024, 2 * i));
    s.resize(m);
    if (with_omega) omega.resize(m);
  };

  // Shape from our own section, else from the first row's columns (checked to be uniform).
  const bool have_shape_item = !shape_item.empty();
  if (have_shape_item) {
    for (const auto& k : kShapeNames)
      if (!shape_item.count(k)) in.fail("'ITEM: RODPILE SHAPE' lacks the value '" + k + "'");
    s.shape.diameter = shape_item["diameter"];
    s.shape.length = shape_item["length"];
    s.shape.mass = shape_item["mass"];
    s.shape.inertia_perp = shape_item["inertia_perp"];
    s.shape.inertia_axial = shape_item["inertia_axial"];
  }
  double row_diam = 0, row_len = 0;
  bool have_row_shape = false;

  const auto num = [&](const std::vector<std::string_view>& tok, int c) {
    double v = 0;
    if (!parse_double(tok[static_cast<std::size_t>(c)], v))
      in.fail("column '" + cols[static_cast<std::size_t>(c)] + "': expected a number, found '" +
              std::string(tok[static_cast<std::size_t>(c)]) + "'");
    return v;
  };
  const auto integer = [&](const std::vector<std::string_view>& tok, int c) {
    std::int64_t v = 0;
    if (!parse_int64(tok[static_cast<std::size_t>(c)], v))
      in.fail("column '" + cols[static_cast<std::size_t>(c)] + "': expected an integer, found '" +
              std::string(tok[static_cast<std::size_t>(c)]) + "'");
    return v;
  };

  std::unordered_set<std::int64_t> ids;
  for (std::size_t i = 0; i < n; ++i) {
    grow(i);
    if (!in.next(line))
      in.fail("unexpected end of file: expected " + std::to_string(n) + " atom rows, found " +
              std::to_string(i));
    if (starts_with(trim(line), "ITEM:"))
      in.fail("'ITEM: NUMBER OF ATOMS' is " + std::to_string(n) + " but the frame has only " +
              std::to_string(i) + " rows");
    const auto tok = split_ws(line);
    if (tok.size() != cols.size())
      in.fail("expected " + std::to_string(cols.size()) + " columns, found " + std::to_string(tok.size()));
    s.id[i] = integer(tok, c_id);
    if (!ids.insert(s.id[i]).second) in.fail("duplicate rod id " + std::to_string(s.id[i]));
    Vec3 x{num(tok, c_pos[0]), num(tok, c_pos[1]), num(tok, c_pos[2])};
    if (pos_kind == PosKind::Scaled)
      for (int k = 0; k < 3; ++k) x[k] = s.box.lo[k] + x[k] * s.box.length(k);
    s.pos[i] = x;
    if (initial_state)
      for (int k = 0; k < 2; ++k)
        if (!s.box.periodic[k] && !(x[k] >= s.box.lo[k] && x[k] <= s.box.hi[k]))
          in.fail(
              "rod id " + std::to_string(s.id[i]) + " at " + "xyz"[k] + " = " + std::to_string(x[k]) +
              " lies outside the box on the non-periodic " + "xyz"[k] + " axis [" +
              std::to_string(s.box.lo[k]) + ", " + std::to_string(s.box.hi[k]) +
              "]: an initial state starts inside the collapse's walls (a state that has left its box, "
              "such as a collapse's final.dump, is continued with `rodpile run --branch`, or give it a box "
              "that holds it)");
    if (c_q[0] >= 0) {
      s.quat[i] = Quat{num(tok, c_q[0]), num(tok, c_q[1]), num(tok, c_q[2]), num(tok, c_q[3])};
      const double q2 = s.quat[i].w * s.quat[i].w + s.quat[i].x * s.quat[i].x + s.quat[i].y * s.quat[i].y +
                        s.quat[i].z * s.quat[i].z;
      if (!(q2 > 0) || !std::isfinite(q2))
        in.fail("rod id " + std::to_string(s.id[i]) +
                ": its orientation quaternion has zero or non-finite norm");
    }
    if (c_vel[0] >= 0) s.vel[i] = {num(tok, c_vel[0]), num(tok, c_vel[1]), num(tok, c_vel[2])};
    if (c_L[0] >= 0) s.angmom[i] = {num(tok, c_L[0]), num(tok, c_L[1]), num(tok, c_L[2])};
    if (!omega.empty()) omega[i] = {num(tok, c_w[0]), num(tok, c_w[1]), num(tok, c_w[2])};
    if (c_img[0] >= 0)
      for (int k = 0; k < 3; ++k) s.image[i][k] = static_cast<int>(integer(tok, c_img[k]));
    if (!have_shape_item) {
      double d = -1, l = 0;
      if (c_shape[0] >= 0) {
        d = num(tok, c_shape[0]);
        l = 0.5 * num(tok, c_shape[2]);
      } else if (c_diam >= 0) {
        d = num(tok, c_diam);
      } else if (c_rad >= 0) {
        d = 2.0 * num(tok, c_rad);
      }
      if (d >= 0) {
        if (!have_row_shape) {
          row_diam = d;
          row_len = l;
          have_row_shape = true;
        } else if (d != row_diam || l != row_len) {
          in.fail("rod shape differs from the first row (rodpile handles monodisperse rods only)");
        }
      }
    }
  }
  // More rows than the count?
  detail::expect_frame_end(in, line, "ITEM: NUMBER OF ATOMS", n);
  if (!have_shape_item && have_row_shape) s.shape = RodShape::uniform(row_diam, row_len, 1.0);
  for (std::size_t i = 0; i < omega.size(); ++i) s.angmom[i] = s.angmom_from_omega(i, omega[i]);
}

DumpReader::DumpReader(const std::string& path, bool initial_state)
    : impl_(std::make_unique<Impl>(path, initial_state)) {}
DumpReader::~DumpReader() = default;

bool DumpReader::next(State& out) {
  auto cols = impl_->read_header();
  if (!cols) return false;
  State s;
  impl_->read_rows(*cols, s);
  out = std::move(s);
  columns_ = std::move(*cols);
  ++frame_;
  return true;
}

bool DumpReader::skip() {
  auto cols = impl_->read_header();
  if (!cols) return false;
  impl_->skip_rows(impl_->head.count);
  columns_ = std::move(*cols);
  ++frame_;
  return true;
}

State read_dump(const std::string& path, std::size_t frame) {
  DumpReader r(path);
  for (std::size_t k = 0; k < frame; ++k)
    if (!r.skip())
      throw FormatError(path + ": frame " + std::to_string(frame) + " requested but the dump has only " +
                        std::to_string(k) + " frame(s)");
  State s;
  if (!r.next(s))
    throw FormatError(path + ": frame " + std::to_string(frame) + " requested but the dump has only " +
                      std::to_string(frame) + " frame(s)");
  return s;
}

State read_initial_state(const std::string& path) {
  DumpReader r(path, /*initial_state=*/true);
  State s;
  if (!r.next(s)) throw FormatError(path + ": no frame (an initial state needs one)");
  return s;
}

std::vector<State> read_dump_all(const std::string& path) {
  DumpReader r(path);
  std::vector<State> frames;
  State s;
  while (r.next(s)) frames.push_back(std::move(s));
  return frames;
}

std::size_t count_dump_frames(const std::string& path) {
  DumpReader r(path);
  while (r.skip()) {
  }
  return r.frame_index();
}

}  // namespace rodpile::io
