#include "io/contacts_dump.hpp"

#include <array>
#include <stdexcept>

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

const std::vector<std::string>& contact_dump_columns() {
  static const std::vector<std::string> cols = {
      "id_i",    "id_j", "cap", "pointx",  "pointy", "pointz", "normalx",    "normaly", "normalz",
      "overlap", "s_i",  "s_j", "fnx",     "fny",    "fnz",    "ftx",        "fty",     "ftz",
      "xix",     "xiy",  "xiz", "sliding", "end_i",  "end_j",  "spring_cap", "opening", "slip"};
  return cols;
}

std::string format_contacts_frame(const ContactFrame& f) {
  std::string o;
  o.reserve(512 + f.contacts.size() * 460);
  detail::append_frame_header(o, f.time, f.step, "ITEM: NUMBER OF ENTRIES", f.contacts.size(), f.box);
  o += "ITEM: ENTRIES";
  for (const auto& c : contact_dump_columns()) (o += ' ') += c;
  o += '\n';
  const auto num = [&o](double v) {
    o += ' ';
    append_double(o, v);
  };
  const auto vec = [&num](const Vec3& v) {
    num(v.x);
    num(v.y);
    num(v.z);
  };
  for (const auto& c : f.contacts) {
    append_int(o, c.id_i);
    o += ' ';
    append_int(o, c.id_j);
    o += ' ';
    append_int(o, c.cap);
    vec(c.point);
    vec(c.normal);
    num(c.overlap);
    num(c.s_i);
    num(c.s_j);
    vec(c.fn);
    vec(c.ft);
    vec(c.xi);
    o += c.sliding ? " 1" : " 0";
    o += c.end_i ? " 1" : " 0";
    o += c.end_j ? " 1" : " 0";
    o += c.spring_cap ? " 1" : " 0";
    o += c.opening ? " 1" : " 0";
    num(c.slip);
    o += '\n';
  }
  return o;
}

void write_contacts_dump(const std::string& path, const ContactFrame& frame) {
  detail::write_text_file(path, format_contacts_frame(frame));
}

struct ContactDumpWriter::Impl : detail::FrameFile {
  using FrameFile::FrameFile;
};

ContactDumpWriter::ContactDumpWriter(const std::string& path, Mode mode)
    : impl_(std::make_unique<Impl>(path, mode == Mode::Append)) {}
ContactDumpWriter::~ContactDumpWriter() = default;

void ContactDumpWriter::write(const ContactFrame& frame) {
  if (!impl_) throw std::runtime_error("ContactDumpWriter: write after close");
  impl_->write_frame(format_contacts_frame(frame));
  ++frames_;
}

void ContactDumpWriter::close() {
  if (impl_) impl_->close();
  impl_.reset();
}

struct ContactDumpReader::Impl {
  LineReader in;
  std::string line;
  detail::FrameHeader head;
  explicit Impl(const std::string& path) : in(path) {}

  bool read(ContactFrame& out) {
    // LAMMPS local dumps may lack the box (then the default Box) and name the count item after
    // what they hold; a second ITEM: TIMESTEP before the section replaces the first.
    static constexpr detail::FrameHeaderFormat kFormat{.section = "ITEM: ENTRIES",
                                                       .count_item = "ITEM: NUMBER OF ENTRIES",
                                                       .any_count_item = true,
                                                       .count_noun = "entry",
                                                       .require_box = false,
                                                       .repeated_timestep_ok = true};
    if (!detail::read_frame_header(in, kFormat, head)) return false;
    ContactFrame f;
    f.time = head.time;
    if (head.box) f.box = *head.box;
    read_rows(head.columns, static_cast<std::size_t>(head.count), f);
    f.step = head.step;
    out = std::move(f);
    return true;
  }

  void read_rows(const std::vector<std::string>& cols, std::size_t n, ContactFrame& f) {
    const auto find = [&cols](std::string_view name) -> int {
      for (std::size_t k = 0; k < cols.size(); ++k)
        if (cols[k] == name) return static_cast<int>(k);
      return -1;
    };
    const int ci = find("id_i"), cj = find("id_j");
    if (ci < 0 || cj < 0) in.fail("'ITEM: ENTRIES' needs the columns id_i and id_j");
    const int ccap = find("cap");
    const auto f3 = [&](const char* base) {
      const std::string b(base);
      return std::array<int, 3>{find(b + "x"), find(b + "y"), find(b + "z")};
    };
    const auto cpt = f3("point"), cnr = f3("normal"), cfn = f3("fn"), cft = f3("ft"), cxi = f3("xi");
    const int cov = find("overlap"), csi = find("s_i"), csj = find("s_j");
    const int csl = find("sliding"), cei = find("end_i"), cej = find("end_j");
    const int csc = find("spring_cap"), cop = find("opening"), csp = find("slip");  // since 2026-12-21

    // Grown as rows arrive: a count far beyond the rows present must not allocate for the count.
    f.contacts.clear();
    f.contacts.reserve(std::min<std::size_t>(n, 4096));
    for (std::size_t r = 0; r < n; ++r) {
      if (!in.next(line))
        in.fail("unexpected end of file: expected " + std::to_string(n) + " entry rows, found " +
                std::to_string(r));
      if (starts_with(trim(line), "ITEM:"))
        in.fail("'ITEM: NUMBER OF ENTRIES' is " + std::to_string(n) + " but the frame has only " +
                std::to_string(r) + " rows");
      f.contacts.emplace_back();
      const auto tok = split_ws(line);
      if (tok.size() != cols.size())
        in.fail("expected " + std::to_string(cols.size()) + " columns, found " + std::to_string(tok.size()));
      const auto num = [&](int c, double& dst) {
        if (c < 0) return;
        if (!parse_double(tok[static_cast<std::size_t>(c)], dst))
          in.fail("column '" + cols[static_cast<std::size_t>(c)] + "': expected a number, found '" +
                  std::string(tok[static_cast<std::size_t>(c)]) + "'");
      };
      const auto integer = [&](int c) -> std::int64_t {
        std::int64_t v = 0;
        if (!parse_int64(tok[static_cast<std::size_t>(c)], v))
          in.fail("column '" + cols[static_cast<std::size_t>(c)] + "': expected an integer, found '" +
                  std::string(tok[static_cast<std::size_t>(c)]) + "'");
        return v;
      };
      const auto vec = [&](const std::array<int, 3>& c, Vec3& v) {
        num(c[0], v.x);
        num(c[1], v.y);
        num(c[2], v.z);
      };
      const auto flag = [&](int c, bool& b) {
        if (c < 0) return;
        const auto v = integer(c);
        if (v != 0 && v != 1)
          in.fail("column '" + cols[static_cast<std::size_t>(c)] + "': expected 0 or 1, found '" +
                  std::string(tok[static_cast<std::size_t>(c)]) + "'");
        b = v == 1;
      };
      ContactRecord& c = f.contacts[r];
      c.id_i = integer(ci);
      c.id_j = integer(cj);
      if (ccap >= 0) {
        const std::int64_t cap = integer(ccap);
        if (cap < -1 || cap > 5)  // 0, 1: the end caps; 2-5: a plate's edges (physics/wall.hpp, wall_sites)
          in.fail("column 'cap': expected -1 to 5, found " + std::to_string(cap));
        c.cap = static_cast<int>(cap);
      }
      vec(cpt, c.point);
      vec(cnr, c.normal);
      num(cov, c.overlap);
      num(csi, c.s_i);
      num(csj, c.s_j);
      vec(cfn, c.fn);
      vec(cft, c.ft);
      vec(cxi, c.xi);
      flag(csl, c.sliding);
      flag(cei, c.end_i);
      flag(cej, c.end_j);
      flag(csc, c.spring_cap);
      flag(cop, c.opening);
      num(csp, c.slip);
    }
    // More rows than the count?
    detail::expect_frame_end(in, line, "ITEM: NUMBER OF ENTRIES", n);
  }
};

ContactDumpReader::ContactDumpReader(const std::string& path) : impl_(std::make_unique<Impl>(path)) {}
ContactDumpReader::~ContactDumpReader() = default;

bool ContactDumpReader::next(ContactFrame& out) {
  if (!impl_->read(out)) return false;
  ++frame_;
  return true;
}

ContactFrame read_contacts_dump(const std::string& path, std::size_t frame) {
  ContactDumpReader r(path);
  ContactFrame f;
  for (std::size_t k = 0; k <= frame; ++k)
    if (!r.next(f))
      throw FormatError(path + ": frame " + std::to_string(frame) + " requested but the file has only " +
                        std::to_string(k) + " frame(s)");
  return f;
}

std::vector<ContactFrame> read_contacts_dump_all(const std::string& path) {
  ContactDumpReader r(path);
  std::vector<ContactFrame> v;
  ContactFrame f;
  while (r.next(f)) v.push_back(std::move(f));
  return v;
}

}  // namespace rodpile::io
