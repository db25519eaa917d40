#include "io/checkpoint.hpp"

#include <zlib.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <optional>
#include <stdexcept>
#include <type_traits>

#include "io/atomic_file.hpp"
#include "io/text_io.hpp"

namespace rodpile::io {
namespace {

constexpr char kMagic[12] = {'R', 'O', 'D', 'P', 'I', 'L', 'E', 'C', 'K', 'P', 'T', '\0'};
constexpr std::uint32_t kEndianMarker = 0x01020304u;
constexpr std::size_t kHeaderSize = 44;

std::uint32_t crc32_of(const std::uint8_t* p, std::size_t n) {
  return static_cast<std::uint32_t>(crc32_z(crc32_z(0L, Z_NULL, 0), p, n));
}

std::uint32_t byteswap32(std::uint32_t v) {
  return (v >> 24) | ((v >> 8) & 0xff00u) | ((v << 8) & 0xff0000u) | (v << 24);
}

class ByteWriter {
 public:
  template <class T>
  void put(const T& v) {
    static_assert(std::is_trivially_copyable_v<T>);
    const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
    buf_.insert(buf_.end(), p, p + sizeof(T));
  }
  void put(const Vec3& v) {
    put(v.x);
    put(v.y);
    put(v.z);
  }
  void put_bytes(const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    buf_.insert(buf_.end(), b, b + n);
  }
  void put_string(const std::string& s) {
    put(static_cast<std::uint64_t>(s.size()));
    put_bytes(s.data(), s.size());
  }
  std::vector<std::uint8_t>& bytes() { return buf_; }

 private:
  std::vector<std::uint8_t> buf_;
};

class ByteReader {
 public:
  ByteReader(const std::uint8_t* p, std::size_t n, std::string where)
      : p_(p), n_(n), where_(std::move(where)) {}
  template <class T>
  T get() {
    static_assert(std::is_trivially_copyable_v<T>);
    need(sizeof(T));
    T v;
    std::memcpy(&v, p_ + off_, sizeof(T));
    off_ += sizeof(T);
    return v;
  }
  Vec3 get_vec3() {
    Vec3 v;
    v.x = get<double>();
    v.y = get<double>();
    v.z = get<double>();
    return v;
  }
  std::string get_string() {
    const auto len = get<std::uint64_t>();
    need(len);
    std::string s(reinterpret_cast<const char*>(p_ + off_), static_cast<std::size_t>(len));
    off_ += static_cast<std::size_t>(len);
    return s;
  }
  /// A count of records of `record_bytes` each; checked against the bytes left so a corrupt count
  /// cannot trigger a huge allocation.
  std::size_t get_count(std::size_t record_bytes) {
    const auto c = get<std::uint64_t>();
    if (record_bytes > 0 && c > (n_ - off_) / record_bytes) fail("record count exceeds section size");
    return static_cast<std::size_t>(c);
  }
  void expect_end() const {
    if (off_ != n_) fail("section has " + std::to_string(n_ - off_) + " unexpected trailing bytes");
  }
  [[noreturn]] void fail(const std::string& what) const { throw FormatError(where_ + ": " + what); }

 private:
  void need(std::uint64_t k) const {
    if (k > n_ - off_) fail("section is shorter than its contents require");
  }
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t off_ = 0;
  std::string where_;
};

void add_section(ByteWriter& payload, std::uint32_t& count, const char (&tag)[5], ByteWriter&& body) {
  payload.put_bytes(tag, 4);
  payload.put(static_cast<std::uint64_t>(body.bytes().size()));
  payload.put_bytes(body.bytes().data(), body.bytes().size());
  ++count;
}

/// A section of one `field` per history (count, then the values in the histories' order).
template <class H, class T>
void add_per_history(ByteWriter& payload, std::uint32_t& count, const char (&tag)[5],
                     const std::vector<H>& hs, T H::*field) {
  ByteWriter b;
  b.put(static_cast<std::uint64_t>(hs.size()));
  for (const H& h : hs) b.put(h.*field);
  add_section(payload, count, tag, std::move(b));
}

/// Read such a section's values (matched to the histories once every section is read).
template <class T>
std::vector<T> get_per_history(ByteReader& r) {
  std::vector<T> v(r.get_count(sizeof(T)));
  for (auto& x : v) x = r.get<T>();
  return v;
}

/// The values of a per-history section into `field` of each history; an error message when the
/// counts differ ("" otherwise, or when the file lacks the section).
template <class H, class T>
std::string attach_per_history(const std::optional<std::vector<T>>& vals, std::vector<H>& hs, T H::*field,
                               const char* tag, const char* noun) {
  if (!vals) return "";
  if (vals->size() != hs.size())
    return std::string("section ") + tag + " has " + std::to_string(vals->size()) + " entries for " +
           std::to_string(hs.size()) + " " + noun;
  for (std::size_t k = 0; k < hs.size(); ++k) hs[k].*field = (*vals)[k];
  return "";
}

}  // namespace

std::vector<std::uint8_t> encode_checkpoint(const CheckpointData& d) {
  const State& s = d.state;
  const std::size_t n = s.size();
  if (s.id.size() != n || s.quat.size() != n || s.vel.size() != n || s.angmom.size() != n ||
      s.image.size() != n)
    throw std::runtime_error("encode_checkpoint: State arrays have inconsistent sizes");

  ByteWriter payload;
  std::uint32_t sections = 0;
  {
    ByteWriter b;
    b.put(static_cast<std::int64_t>(s.step));
    b.put(s.time);
    b.put(static_cast<std::int32_t>(d.stage_index));
    b.put(static_cast<std::int32_t>(0));
    b.put(static_cast<std::int64_t>(d.stage_step));
    add_section(payload, sections, "META", std::move(b));
  }
  {
    ByteWriter b;
    b.put(s.box.lo);
    b.put(s.box.hi);
    for (int k = 0; k < 3; ++k) b.put(static_cast<std::uint8_t>(s.box.periodic[k] ? 1 : 0));
    add_section(payload, sections, "BOX_", std::move(b));
  }
  {
    ByteWriter b;
    b.put(s.shape.diameter);
    b.put(s.shape.length);
    b.put(s.shape.mass);
    b.put(s.shape.inertia_perp);
    b.put(s.shape.inertia_axial);
    add_section(payload, sections, "SHAP", std::move(b));
  }
  {
    ByteWriter b;
    b.put(static_cast<std::uint64_t>(n));
    for (auto v : s.id) b.put(static_cast<std::int64_t>(v));
    for (const auto& v : s.pos) b.put(v);
    for (const auto& q : s.quat) {
      b.put(q.w);
      b.put(q.x);
      b.put(q.y);
      b.put(q.z);
    }
    for (const auto& v : s.vel) b.put(v);
    for (const auto& v : s.angmom) b.put(v);
    for (const auto& im : s.image)
      for (int k = 0; k < 3; ++k) b.put(static_cast<std::int32_t>(im[k]));
    add_section(payload, sections, "RODS", std::move(b));
  }
  const auto vec_section = [&](const char(&tag)[5], const std::vector<Vec3>& v) {
    ByteWriter b;
    b.put(static_cast<std::uint64_t>(v.size()));
    for (const auto& x : v) b.put(x);
    add_section(payload, sections, tag, std::move(b));
  };
  vec_section("FORC", d.force);
  vec_section("TORQ", d.torque);
  {
    ByteWriter b;
    b.put(static_cast<std::uint64_t>(d.pair_history.size()));
    for (const auto& h : d.pair_history) {
      b.put(static_cast<std::int64_t>(h.id_i));
      b.put(static_cast<std::int64_t>(h.id_j));
      b.put(h.xi);
    }
    add_section(payload, sections, "PHIS", std::move(b));
  }
  {
    ByteWriter b;
    b.put(static_cast<std::uint64_t>(d.floor_history.size()));
    for (const auto& h : d.floor_history) {
      b.put(static_cast<std::int64_t>(h.id));
      b.put(static_cast<std::int32_t>(h.cap));
      b.put(static_cast<std::int32_t>(h.wall));  // reserved (0) in version 1: the floor
      b.put(h.xi);
    }
    add_section(payload, sections, "FHIS", std::move(b));
  }
  // One value per pair / floor history, in PHIS and FHIS order: the slip windows' accumulators
  // (absent in files before them: zero slip) and the state bits (absent: recomputed on restore).
  add_per_history(payload, sections, "PSLP", d.pair_history, &PairHistory::slip);
  add_per_history(payload, sections, "FSLP", d.floor_history, &FloorHistory::slip);
  add_per_history(payload, sections, "PFLG", d.pair_history, &PairHistory::flags);
  add_per_history(payload, sections, "FFLG", d.floor_history, &FloorHistory::flags);
  {
    ByteWriter b;
    b.put(static_cast<std::uint64_t>(d.rng_state.size()));
    for (auto w : d.rng_state) b.put(static_cast<std::uint64_t>(w));
    add_section(payload, sections, "RNG_", std::move(b));
  }
  {
    ByteWriter b;
    b.put_string(d.config_toml);
    add_section(payload, sections, "CONF", std::move(b));
  }
  {
    ByteWriter b;
    b.put(static_cast<std::uint64_t>(d.scalars.size()));
    for (const auto& [k, v] : d.scalars) {
      b.put_string(k);
      b.put(v);
    }
    add_section(payload, sections, "SCAL", std::move(b));
  }

  const auto& pl = payload.bytes();
  ByteWriter out;
  out.put_bytes(kMagic, sizeof kMagic);
  out.put(kCheckpointVersion);
  out.put(kEndianMarker);
  out.put(sections);
  out.put(static_cast<std::uint32_t>(0));
  out.put(static_cast<std::uint64_t>(pl.size()));
  out.put(crc32_of(pl.data(), pl.size()));
  out.put(crc32_of(out.bytes().data(), out.bytes().size()));
  out.put_bytes(pl.data(), pl.size());
  return std::move(out.bytes());
}

CheckpointData decode_checkpoint(const std::vector<std::uint8_t>& bytes, const std::string& name) {
  const std::string who = "checkpoint '" + name + "'";
  const auto fail = [&who](const std::string& what) -> FormatError { return FormatError(who + ": " + what); };
  const std::size_t probe = std::min(bytes.size(), sizeof kMagic);
  if (probe == 0 || std::memcmp(bytes.data(), kMagic, probe) != 0)
    throw fail(bytes.empty() ? "not a rodpile checkpoint (empty file)"
                             : "not a rodpile checkpoint (bad magic bytes)");
  if (bytes.size() < kHeaderSize)
    throw fail("truncated file (" + std::to_string(bytes.size()) + " bytes, the header alone needs " +
               std::to_string(kHeaderSize) + ")");
  ByteReader h(bytes.data() + sizeof kMagic, kHeaderSize - sizeof kMagic, who + " header");
  const auto version = h.get<std::uint32_t>();
  const auto marker = h.get<std::uint32_t>();
  const auto nsections = h.get<std::uint32_t>();
  (void)h.get<std::uint32_t>();  // reserved
  const auto payload_len = h.get<std::uint64_t>();
  const auto payload_crc = h.get<std::uint32_t>();
  const auto header_crc = h.get<std::uint32_t>();

  if (marker != kEndianMarker) {
    if (marker == byteswap32(kEndianMarker))
      throw fail("written on a machine with the opposite byte order; not supported");
    throw fail("corrupt header (bad endianness marker)");
  }
  if (version == 0 || version > kCheckpointVersion)
    throw fail("unsupported checkpoint format version " + std::to_string(version) +
               " (this build reads versions 1.." + std::to_string(kCheckpointVersion) + ")");
  if (crc32_of(bytes.data(), kHeaderSize - 4) != header_crc)
    throw fail("corrupt header (header checksum mismatch)");
  const std::size_t have = bytes.size() - kHeaderSize;
  if (payload_len > have)
    throw fail("truncated file (payload has " + std::to_string(have) + " of " + std::to_string(payload_len) +
               " bytes)");
  if (payload_len < have)
    throw fail("unexpected " + std::to_string(have - payload_len) + " trailing bytes after the payload");
  const std::uint8_t* pl = bytes.data() + kHeaderSize;
  if (crc32_of(pl, have) != payload_crc) throw fail("checksum mismatch (file is corrupted)");

  CheckpointData d;
  State& s = d.state;
  // PSLP, FSLP, PFLG, FFLG: matched to the histories once all sections are read
  std::optional<std::vector<double>> slips[2];
  std::optional<std::vector<std::uint8_t>> flags[2];
  bool have_meta = false, have_box = false, have_shape = false, have_rods = false;
  std::size_t off = 0;
  for (std::uint32_t k = 0; k < nsections; ++k) {
    if (have - off < 12) throw fail("section table runs past the payload");
    char tagc[5] = {0, 0, 0, 0, 0};
    std::memcpy(tagc, pl + off, 4);
    std::uint64_t len = 0;
    std::memcpy(&len, pl + off + 4, sizeof len);
    off += 12;
    if (len > have - off) throw fail(std::string("section ") + tagc + " runs past the payload");
    const std::string tag(tagc);
    ByteReader r(pl + off, static_cast<std::size_t>(len), who + " section " + tag);
    off += static_cast<std::size_t>(len);

    if (tag == "META") {
      s.step = r.get<std::int64_t>();
      s.time = r.get<double>();
      d.stage_index = r.get<std::int32_t>();
      (void)r.get<std::int32_t>();
      d.stage_step = r.get<std::int64_t>();
      have_meta = true;
    } else if (tag == "BOX_") {
      s.box.lo = r.get_vec3();
      s.box.hi = r.get_vec3();
      for (int j = 0; j < 3; ++j) s.box.periodic[j] = r.get<std::uint8_t>() != 0;
      have_box = true;
    } else if (tag == "SHAP") {
      s.shape.diameter = r.get<double>();
      s.shape.length = r.get<double>();
      s.shape.mass = r.get<double>();
      s.shape.inertia_perp = r.get<double>();
      s.shape.inertia_axial = r.get<double>();
      have_shape = true;
    } else if (tag == "RODS") {
      const std::size_t n = r.get_count(8 + 24 + 32 + 24 + 24 + 12);
      s.resize(n);
      for (auto& v : s.id) v = r.get<std::int64_t>();
      for (auto& v : s.pos) v = r.get_vec3();
      for (auto& q : s.quat) {
        q.w = r.get<double>();
        q.x = r.get<double>();
        q.y = r.get<double>();
        q.z = r.get<double>();
      }
      for (auto& v : s.vel) v = r.get_vec3();
      for (auto& v : s.angmom) v = r.get_vec3();
      for (auto& im : s.image)
        for (int j = 0; j < 3; ++j) im[j] = r.get<std::int32_t>();
      have_rods = true;
    } else if (tag == "FORC" || tag == "TORQ") {
      auto& v = tag == "FORC" ? d.force : d.torque;
      v.resize(r.get_count(24));
      for (auto& x : v) x = r.get_vec3();
    } else if (tag == "PHIS") {
      d.pair_history.resize(r.get_count(40));
      for (auto& ph : d.pair_history) {
        ph.id_i = r.get<std::int64_t>();
        ph.id_j = r.get<std::int64_t>();
        ph.xi = r.get_vec3();
      }
    } else if (tag == "FHIS") {
      d.floor_history.resize(r.get_count(40));
      for (auto& fh : d.floor_history) {
        fh.id = r.get<std::int64_t>();
        fh.cap = r.get<std::int32_t>();
        fh.wall = r.get<std::int32_t>();
        fh.xi = r.get_vec3();
      }
    } else if (tag == "PSLP" || tag == "FSLP") {
      slips[tag == "PSLP" ? 0 : 1] = get_per_history<double>(r);
    } else if (tag == "PFLG" || tag == "FFLG") {
      flags[tag == "PFLG" ? 0 : 1] = get_per_history<std::uint8_t>(r);
    } else if (tag == "RNG_") {
      d.rng_state.resize(r.get_count(8));
      for (auto& w : d.rng_state) w = r.get<std::uint64_t>();
    } else if (tag == "CONF") {
      d.config_toml = r.get_string();
    } else if (tag == "SCAL") {
      const std::size_t m = r.get_count(16);
      for (std::size_t j = 0; j < m; ++j) {
        std::string key = r.get_string();
        d.scalars[std::move(key)] = r.get<double>();
      }
    } else {
      continue;  // unknown section from a newer writer: skip
    }
    r.expect_end();
  }
  if (off != have) throw fail("payload holds data beyond its last section");
  for (const std::string& e :
       {attach_per_history(slips[0], d.pair_history, &PairHistory::slip, "PSLP", "pair histories"),
        attach_per_history(slips[1], d.floor_history, &FloorHistory::slip, "FSLP", "floor histories"),
        attach_per_history(flags[0], d.pair_history, &PairHistory::flags, "PFLG", "pair histories"),
        attach_per_history(flags[1], d.floor_history, &FloorHistory::flags, "FFLG", "floor histories")})
    if (!e.empty()) throw fail(e);
  if (!have_meta || !have_box || !have_shape || !have_rods)
    throw fail("missing a required section (META, BOX_, SHAP and RODS are required)");
  if (!d.force.empty() && d.force.size() != s.size())
    throw fail("force array has " + std::to_string(d.force.size()) + " entries for " +
               std::to_string(s.size()) + " rods");
  if (!d.torque.empty() && d.torque.size() != s.size())
    throw fail("torque array has " + std::to_string(d.torque.size()) + " entries for " +
               std::to_string(s.size()) + " rods");
  return d;
}

void write_checkpoint(const std::string& path, const CheckpointData& data) {
  write_file_atomic(path, encode_checkpoint(data));
}

CheckpointData read_checkpoint(const std::string& path) {
  return decode_checkpoint(read_file_bytes(path), path);
}

}  // namespace rodpile::io
