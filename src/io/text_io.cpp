#include "io/text_io.hpp"

#include <zlib.h>

#include <cctype>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <stdexcept>
#include <utility>

#include "io/atomic_file.hpp"

namespace rodpile::io::detail {

bool has_gz_suffix(const std::string& path) {
  return path.size() >= 3 && path.compare(path.size() - 3, 3, ".gz") == 0;
}

TextWriter::TextWriter(const std::string& path, Mode mode) : path_(path) {
  const bool append = mode == Mode::Append;
  if (has_gz_suffix(path)) {
    // Appending to a gzip file adds a new gzip member; zlib, Python and OVITO read such
    // multi-member files as one stream.
    gz_ = gzopen(path.c_str(), append ? "ab" : "wb");
    if (!gz_) throw WriteError("cannot open '" + path + "' for writing: " + std::strerror(errno));
  } else {
    file_ = std::fopen(path.c_str(), append ? "ab" : "wb");
    if (!file_) throw WriteError("cannot open '" + path + "' for writing: " + std::strerror(errno));
  }
}

TextWriter::~TextWriter() {
  try {
    close();
  } catch (...) {
    // Destructors must not throw; callers who care call close() themselves.
  }
}

void TextWriter::write(std::string_view text) {
  if (text.empty()) return;
  if (gz_) {
    const int n = gzwrite(static_cast<gzFile>(gz_), text.data(), static_cast<unsigned>(text.size()));
    if (n <= 0 || static_cast<std::size_t>(n) != text.size())
      throw WriteError("write failed for '" + path_ + "' (gzip)");
  } else if (file_) {
    if (std::fwrite(text.data(), 1, text.size(), file_) != text.size())
      throw WriteError("write failed for '" + path_ + "': " + std::strerror(errno));
  } else {
    throw WriteError("write to closed file '" + path_ + "'");
  }
}

void TextWriter::flush() {
  if (gz_) {
    if (gzflush(static_cast<gzFile>(gz_), Z_SYNC_FLUSH) != Z_OK)
      throw WriteError("flush failed for '" + path_ + "' (gzip)");
  } else if (file_) {
    if (std::fflush(file_) != 0)
      throw WriteError("flush failed for '" + path_ + "': " + std::strerror(errno));
  }
}

void TextWriter::close() {
  if (gz_) {
    const int rc = gzclose(static_cast<gzFile>(gz_));
    gz_ = nullptr;
    if (rc != Z_OK) throw WriteError("close failed for '" + path_ + "' (gzip)");
  }
  if (file_) {
    const int rc = std::fclose(file_);
    file_ = nullptr;
    if (rc != 0) throw WriteError("close failed for '" + path_ + "': " + std::strerror(errno));
  }
}

LineReader::LineReader(const std::string& path) : path_(path), buf_(1 << 16) {
  gz_ = gzopen(path.c_str(), "rb");
  if (!gz_) throw FormatError("cannot open '" + path + "' for reading: " + std::strerror(errno));
  gzbuffer(static_cast<gzFile>(gz_), 1 << 17);
}

LineReader::~LineReader() {
  if (gz_) gzclose(static_cast<gzFile>(gz_));
}

bool LineReader::next(std::string& line) {
  if (have_pushed_) {
    have_pushed_ = false;
    line = std::move(pushed_);
    ++line_no_;
    return true;
  }
  line.clear();
  auto* gz = static_cast<gzFile>(gz_);
  bool got_any = false;
  for (;;) {
    char* r = gzgets(gz, buf_.data(), static_cast<int>(buf_.size()));
    if (!r) {
      int err = Z_OK;
      const char* msg = gzerror(gz, &err);
      if (err != Z_OK && err != Z_STREAM_END)
        throw FormatError(path_ + ":" + std::to_string(line_no_ + 1) + ": read error: " + msg);
      break;
    }
    got_any = true;
    const std::size_t n = std::strlen(r);
    line.append(r, n);
    if (n > 0 && r[n - 1] == '\n') break;  // complete line; otherwise the buffer was too short
  }
  if (!got_any) return false;
  while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
  ++line_no_;
  return true;
}

void LineReader::push_back(std::string line) {
  pushed_ = std::move(line);
  have_pushed_ = true;
  --line_no_;
}

void LineReader::fail(const std::string& message) const {
  throw FormatError(path_ + ":" + std::to_string(line_no_) + ": " + message);
}

void write_text_file(const std::string& path, std::string_view text) {
  TextWriter w(path, TextWriter::Mode::Truncate);
  w.write(text);
  w.close();
}

FrameFile::FrameFile(const std::string& path, bool append)
    : out_(path, append ? TextWriter::Mode::Append : TextWriter::Mode::Truncate) {}

void FrameFile::write_frame(std::string_view frame) {
  out_.write(frame);
  out_.flush();
}

void append_frame_header(std::string& out, double time, std::int64_t step, std::string_view count_item,
                         std::size_t count, const Box& box) {
  out += "ITEM: TIME\n";
  append_double(out, time);
  out += "\nITEM: TIMESTEP\n";
  append_int(out, step);
  out += '\n';
  out += count_item;
  out += '\n';
  append_int(out, static_cast<std::int64_t>(count));
  out += "\nITEM: BOX BOUNDS";
  for (int k = 0; k < 3; ++k) out += box.periodic[k] ? " pp" : " ff";
  out += '\n';
  for (int k = 0; k < 3; ++k) {
    append_double(out, box.lo[k]);
    out += ' ';
    append_double(out, box.hi[k]);
    out += '\n';
  }
}

std::string_view read_value_line(LineReader& in, std::string& line, std::string_view item) {
  if (!in.next(line))
    in.fail("unexpected end of file: expected the value line after '" + std::string(item) + "'");
  return trim(line);
}

namespace {

// The value of a one-line ITEM: one token that `parse` accepts, else "expected <what>, found '<line>'".
template <class T, class Parse>
T one_value(LineReader& in, std::string& line, std::string_view item, const std::string& what, Parse parse) {
  T v{};
  const std::string_view text = read_value_line(in, line, item);
  const auto t = split_ws(text);
  if (t.size() != 1 || !parse(t[0], v)) in.fail("expected " + what + ", found '" + std::string(text) + "'");
  return v;
}

Box read_box_bounds(LineReader& in, std::string& line, std::string_view item_line) {
  constexpr std::string_view kItem = "ITEM: BOX BOUNDS";
  const auto flags = split_ws(item_line.substr(kItem.size()));
  for (auto f : flags)
    if (f == "xy" || f == "xz" || f == "yz" || f == "abc")
      in.fail("triclinic box bounds are not supported (rodpile boxes are orthorhombic)");
  if (!flags.empty() && flags.size() != 3)
    in.fail("expected three boundary flags (e.g. 'pp pp ff') after 'ITEM: BOX BOUNDS'");
  Box b;
  // The flags are views into `line`: use them before the value lines overwrite it.
  for (int k = 0; k < 3; ++k) b.periodic[k] = flags.empty() ? true : flags[k] == "pp";
  for (int k = 0; k < 3; ++k) {
    const std::string_view text = read_value_line(in, line, kItem);
    const auto t = split_ws(text);
    if (t.size() != 2 || !parse_double(t[0], b.lo[k]) || !parse_double(t[1], b.hi[k]))
      in.fail("expected 'lo hi' box bounds for axis " + std::string(1, "xyz"[k]) + ", found '" +
              std::string(text) + "'");
  }
  return b;
}

// Skips the value lines of an unknown item up to the next ITEM line (which is read again next).
void skip_item(LineReader& in, std::string& line) {
  while (in.next(line)) {
    if (starts_with(trim(line), "ITEM:")) {
      in.push_back(std::move(line));
      return;
    }
  }
}

}  // namespace

bool read_frame_header(LineReader& in, const FrameHeaderFormat& fmt, FrameHeader& out,
                       const ExtraItem& extra) {
  out = FrameHeader{};
  std::optional<std::int64_t> step, count;
  std::string line;
  bool seen_any = false;
  for (;;) {
    if (!in.next(line)) {
      if (!seen_any) return false;
      in.fail("unexpected end of file: frame header without an '" + std::string(fmt.section) + "' section");
    }
    const std::string_view l = trim(line);
    if (l.empty()) continue;
    if (!starts_with(l, "ITEM:")) in.fail("expected an 'ITEM:' line, found '" + std::string(l) + "'");
    seen_any = true;
    if (l == "ITEM: TIMESTEP") {
      if (step && !fmt.repeated_timestep_ok) {
        std::string noun(fmt.section.substr(std::string_view("ITEM: ").size()));  // "ATOMS" -> "atoms"
        for (char& c : noun) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        in.fail("second 'ITEM: TIMESTEP' before '" + std::string(fmt.section) + "' (previous frame has no " +
                noun + " section)");
      }
      step = one_value<std::int64_t>(in, line, "ITEM: TIMESTEP", "an integer timestep", parse_int64);
    } else if (l == "ITEM: TIME") {
      out.time = one_value<double>(in, line, "ITEM: TIME", "a real simulation time", parse_double);
    } else if (l == fmt.count_item || (fmt.any_count_item && starts_with(l, "ITEM: NUMBER OF"))) {
      count = one_value<std::int64_t>(
          in, line, fmt.count_item, "a non-negative " + std::string(fmt.count_noun) + " count",
          [](std::string_view t, std::int64_t& v) { return parse_int64(t, v) && v >= 0; });
    } else if (starts_with(l, "ITEM: BOX BOUNDS")) {
      out.box = read_box_bounds(in, line, l);
    } else if (starts_with(l, fmt.section)) {
      const std::string section(fmt.section);
      if (!count) in.fail("'" + section + "' before '" + std::string(fmt.count_item) + "'");
      if (fmt.require_box && !out.box) in.fail("'" + section + "' before 'ITEM: BOX BOUNDS'");
      if (!step) in.fail("'" + section + "' before 'ITEM: TIMESTEP'");
      const auto cols = split_ws(l.substr(fmt.section.size()));
      out.columns.assign(cols.begin(), cols.end());
      out.step = *step;
      out.count = *count;
      return true;
    } else if (!extra || !extra(l)) {
      skip_item(in, line);  // unknown section (e.g. ITEM: UNITS)
    }
  }
}

void expect_frame_end(LineReader& in, std::string& line, std::string_view count_item, std::size_t n) {
  while (in.next(line)) {
    if (trim(line).empty()) continue;
    if (!starts_with(trim(line), "ITEM:"))
      in.fail("'" + std::string(count_item) + "' is " + std::to_string(n) + " but the frame has more rows");
    in.push_back(line);
    return;
  }
}

std::vector<std::string_view> split_ws(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  const std::size_t n = line.size();
  while (i < n) {
    while (i < n && (line[i] == ' ' || line[i] == '\t')) ++i;
    if (i >= n) break;
    std::size_t j = i;
    while (j < n && line[j] != ' ' && line[j] != '\t') ++j;
    out.push_back(line.substr(i, j - i));
    i = j;
  }
  return out;
}

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

bool starts_with(std::string_view s, std::string_view prefix) { return s.substr(0, prefix.size()) == prefix; }

bool parse_double(std::string_view tok, double& out) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && ptr == tok.data() + tok.size() && !tok.empty();
}

bool parse_int64(std::string_view tok, std::int64_t& out) {
  if (!tok.empty() && tok.front() == '+') tok.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), out);
  return ec == std::errc() && ptr == tok.data() + tok.size() && !tok.empty();
}

void append_double(std::string& out, double v) {
  char buf[40];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 17);
  (void)ec;  // 40 characters always suffice for 17 digits plus sign and exponent
  out.append(buf, ptr);
}

void append_int(std::string& out, std::int64_t v) {
  char buf[24];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof buf, v);
  (void)ec;
  out.append(buf, ptr);
}

}  // namespace rodpile::io::detail
