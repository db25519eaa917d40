// Fuzzing the parsers (issue 30, class "fuzzing in the test suite"): a mutation driver over the
// corpus in tests/fuzz/<parser>/ (the seeds and every crash found so far, kept as regression
// inputs), run on this build (the sanitizer build in CI catches memory errors and undefined
// behaviour). Each parser must answer any input with a value or a clean refusal: an exception
// derived from std::exception, except std::bad_alloc, std::length_error and std::out_of_range,
// which mean that a size or an index from the input was used unchecked.
//
// Budget: RODPILE_FUZZ_INPUTS inputs per parser, else RODPILE_FUZZ_SECONDS seconds (default 1.5,
// the fast tier); `scripts/test.sh --full` runs FuzzParsers.Million: 10^6 inputs per parser.
// RODPILE_FUZZ_SEED picks the mutation sequence (default 1, so a failure reproduces).
// An input that takes more than 3 s counts as a failure too (a hang in waiting).
// An input that fails, or kills the process (a signal, a sanitizer report), is written to
// $RODPILE_BINARY_DIR/fuzz-crashes/<parser>-<n>; copy it into tests/fuzz/<parser>/ to keep it.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>
#include <zlib.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <sstream>

#include "config/config.hpp"
#include "io/checkpoint.hpp"
#include "io/contacts_dump.hpp"
#include "io/dump.hpp"
#include "sweep/sweep_spec.hpp"
#include "test_paths.hpp"

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/common_interface_defs.h>
#endif

using namespace rodpile;
namespace fs = std::filesystem;

namespace {

using Bytes = std::vector<std::uint8_t>;

// ---- the input under test, saved by a signal handler or a sanitizer's death callback

char g_crash_path[4096];
const std::uint8_t* g_current = nullptr;
std::size_t g_current_size = 0;

void save_current() {
  if (!g_current) return;
  const int fd = ::open(g_crash_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) return;
  std::size_t off = 0;
  while (off < g_current_size) {
    const ssize_t n = ::write(fd, g_current + off, g_current_size - off);
    if (n <= 0) break;
    off += static_cast<std::size_t>(n);
  }
  ::close(fd);
  const char m[] = "\nfuzz: the input that killed the process is in ";
  (void)!::write(2, m, sizeof m - 1);
  (void)!::write(2, g_crash_path, std::strlen(g_crash_path));
  (void)!::write(2, "\n", 1);
}

extern "C" void on_fatal(int sig) {
  save_current();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

void install_crash_guards() {
  for (int s : {SIGSEGV, SIGBUS, SIGFPE, SIGILL, SIGABRT}) std::signal(s, on_fatal);
#if defined(__SANITIZE_ADDRESS__)
  __sanitizer_set_death_callback(save_current);
#endif
}

fs::path crash_dir() {
  const char* b = std::getenv("RODPILE_BINARY_DIR");
  return fs::path(b ? b : ".") / "fuzz-crashes";
}

// ---- mutations

Bytes read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return Bytes(std::istreambuf_iterator<char>(in), {});
}

struct Mutator {
  std::mt19937_64 rng;
  explicit Mutator(std::uint64_t seed) : rng(seed) {}
  std::size_t below(std::size_t n) { return n == 0 ? 0 : static_cast<std::size_t>(rng() % n); }

  // Values that tend to sit on the edge of a check, written as text or as raw bytes.
  const std::vector<std::string> words{"0",
                                       "-1",
                                       "1e308",
                                       "-1e308",
                                       "nan",
                                       "inf",
                                       "1e-320",
                                       "4096",
                                       "2147483648",
                                       "9223372036854775807",
                                       "1e17",
                                       "\"\"",
                                       "[]",
                                       "{}",
                                       "true",
                                       "=",
                                       "[[",
                                       "\n[x]\n",
                                       "\"\\u0000\"",
                                       "ITEM:",
                                       "ITEM: ATOMS id x y z",
                                       "ITEM: NUMBER OF ATOMS\n",
                                       "pp pp ff",
                                       "18446744073709551615",
                                       "0.0",
                                       "1e-5",
                                       "99999999999999999999"};

  void mutate(Bytes& b, const std::vector<Bytes>& corpus) {
    const int n = 1 + static_cast<int>(below(4));
    for (int k = 0; k < n; ++k) {
      const std::size_t at = below(b.size() + 1);
      switch (below(9)) {
        case 0:  // flip a bit
          if (!b.empty()) b[below(b.size())] ^= static_cast<std::uint8_t>(1u << below(8));
          break;
        case 1:  // set a byte
          if (!b.empty()) b[below(b.size())] = static_cast<std::uint8_t>(rng());
          break;
        case 2: {  // insert random bytes
          const std::size_t m = 1 + below(8);
          for (std::size_t i = 0; i < m; ++i)
            b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), std::uint8_t(rng()));
          break;
        }
        case 3: {  // delete a range
          if (b.empty()) break;
          const std::size_t s = below(b.size()), m = std::min(b.size() - s, 1 + below(64));
          b.erase(b.begin() + static_cast<std::ptrdiff_t>(s), b.begin() + static_cast<std::ptrdiff_t>(s + m));
          break;
        }
        case 4: {  // duplicate a range
          if (b.empty()) break;
          const std::size_t s = below(b.size()), m = std::min(b.size() - s, 1 + below(256));
          const Bytes piece(b.begin() + static_cast<std::ptrdiff_t>(s),
                            b.begin() + static_cast<std::ptrdiff_t>(s + m));
          b.insert(b.begin() + static_cast<std::ptrdiff_t>(below(b.size() + 1)), piece.begin(), piece.end());
          break;
        }
        case 5: {  // replace a token (a run of non-space characters) by an edge value
          if (b.empty()) break;
          std::size_t s = below(b.size());
          while (s > 0 && !std::isspace(b[s - 1])) --s;
          std::size_t e = s;
          while (e < b.size() && !std::isspace(b[e])) ++e;
          const std::string& w = words[below(words.size())];
          b.erase(b.begin() + static_cast<std::ptrdiff_t>(s), b.begin() + static_cast<std::ptrdiff_t>(e));
          b.insert(b.begin() + static_cast<std::ptrdiff_t>(s), w.begin(), w.end());
          break;
        }
        case 6: {  // insert an edge value
          const std::string& w = words[below(words.size())];
          b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), w.begin(), w.end());
          break;
        }
        case 7: {  // splice with another corpus entry
          const Bytes& o = corpus[below(corpus.size())];
          if (o.empty()) break;
          const std::size_t s = below(o.size()), m = std::min(o.size() - s, 1 + below(512));
          b.insert(b.begin() + static_cast<std::ptrdiff_t>(at), o.begin() + static_cast<std::ptrdiff_t>(s),
                   o.begin() + static_cast<std::ptrdiff_t>(s + m));
          break;
        }
        default: {  // overwrite 1, 2, 4 or 8 bytes with an integer edge value (binary formats)
          if (b.size() < 8) break;
          static const std::uint64_t edge[] = {0,
                                               1,
                                               0xff,
                                               0x7fffffff,
                                               0xffffffff,
                                               0x7fffffffffffffffULL,
                                               0xffffffffffffffffULL,
                                               0x100000000ULL,
                                               1000000000000ULL};
          const std::uint64_t v = edge[below(std::size(edge))];
          const std::size_t w = std::size_t(1) << below(4), s = below(b.size() - w + 1);
          std::memcpy(b.data() + s, &v, w);
          break;
        }
      }
    }
    if (b.size() > (1u << 20)) b.resize(1u << 20);
  }
};

/// A checkpoint's CRCs (and, mostly, its payload length) made to match a mutated image, so that
/// the mutations reach the section parser behind the checksums.
void reseal_checkpoint(Bytes& b, bool fix_length) {
  constexpr std::size_t kHeader = 44;
  if (b.size() < kHeader) return;
  if (fix_length) {
    const std::uint64_t len = b.size() - kHeader;
    std::memcpy(b.data() + 28, &len, 8);
  }
  const std::uint32_t pc =
      static_cast<std::uint32_t>(crc32_z(crc32_z(0L, Z_NULL, 0), b.data() + kHeader, b.size() - kHeader));
  std::memcpy(b.data() + 36, &pc, 4);
  const std::uint32_t hc = static_cast<std::uint32_t>(crc32_z(crc32_z(0L, Z_NULL, 0), b.data(), 40));
  std::memcpy(b.data() + 40, &hc, 4);
}

// ---- the parsers

struct Target {
  std::string name;
  std::function<void(const Bytes&)> parse;  ///< throws for a refusal
  std::function<void(Bytes&, Mutator&)> after_mutation = nullptr;
};

std::string as_text(const Bytes& b) { return std::string(b.begin(), b.end()); }

/// File-based readers read from a scratch file (in /dev/shm where there is one: no disk I/O).
std::string scratch(const std::string& name) {
  const fs::path shm("/dev/shm");
  const fs::path dir = fs::exists(shm) ? shm : fs::temp_directory_path();
  return (dir / ("rodpile_fuzz_" + std::to_string(getpid()) + "_" + name)).string();
}

void write_scratch(const std::string& path, const Bytes& b) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

Target target(const std::string& name) {
  if (name == "config")
    return {name, [](const Bytes& b) {
              const RunConfig c = parse_config_string(as_text(b), "fuzz.toml");
              // Whatever it accepts must write out and read back to the same configuration.
              const RunConfig again = parse_config_string(to_toml(c), "round trip");
              if (!(to_toml(again) == to_toml(c)))
                throw std::logic_error("to_toml round trip changed the config");
            }};
  if (name == "sweep")
    return {name, [](const Bytes& b) {
              (void)sweep::parse_sweep_string(as_text(b), "fuzz.toml", fs::temp_directory_path().string());
            }};
  if (name == "dump")
    return {name, [p = scratch("state.dump")](const Bytes& b) {
              write_scratch(p, b);
              (void)io::read_dump_all(p);
            }};
  if (name == "contacts")
    return {name, [p = scratch("contacts.dump")](const Bytes& b) {
              write_scratch(p, b);
              (void)io::read_contacts_dump_all(p);
            }};
  if (name == "checkpoint")
    return {name, [](const Bytes& b) { (void)io::decode_checkpoint(b, "fuzz"); },
            [](Bytes& b, Mutator& m) {
              if (m.below(10) < 9) reseal_checkpoint(b, m.below(10) < 8);
            }};
  throw std::invalid_argument("no fuzz target " + name);
}

/// Longest a parser may take on one input [s] (generous for the sanitizer build and a loaded machine).
constexpr double kSlowInput = 3.0;

/// Run one input; returns "" or the reason it counts as a failure (the message class otherwise).
std::string run_one(const Target& t, const Bytes& in, std::string& message) {
  g_current = in.data();
  g_current_size = in.size();
  std::string bad;
  message.clear();
  const auto t0 = std::chrono::steady_clock::now();
  try {
    t.parse(in);
  } catch (const std::bad_alloc&) {
    bad = "std::bad_alloc (a size from the input allocated unchecked)";
  } catch (const std::length_error& e) {
    bad = std::string("std::length_error: ") + e.what();
  } catch (const std::out_of_range& e) {
    bad = std::string("std::out_of_range: ") + e.what();
  } catch (const std::logic_error& e) {
    if (dynamic_cast<const std::invalid_argument*>(&e) == nullptr)
      bad = std::string("logic error: ") + e.what();
    message = e.what();
  } catch (const std::exception& e) {
    message = e.what();
  } catch (...) {
    bad = "an exception not derived from std::exception";
  }
  g_current = nullptr;
  // A small input that takes seconds is a hang in waiting (a huge expansion, a quadratic loop).
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  if (bad.empty() && took > kSlowInput)
    bad = "took " + std::to_string(took) + " s for a " + std::to_string(in.size()) + "-byte input";
  return bad;
}

/// The shape of a refusal: its message without digits and quoted text (new shapes join the
/// corpus, a cheap stand-in for coverage feedback).
std::string shape(const std::string& m) {
  std::string s;
  bool quoted = false;
  for (char c : m.substr(0, 160)) {
    if (c == '\'') quoted = !quoted;
    if (!quoted && !std::isdigit(static_cast<unsigned char>(c))) s += c;
  }
  return s;
}

struct FuzzResult {
  std::size_t inputs = 0, corpus = 0, accepted = 0, shapes = 0;
  std::vector<std::string> failures;
};

FuzzResult fuzz(const std::string& name, std::size_t max_inputs, double seconds, std::uint64_t seed) {
  install_crash_guards();
  fs::create_directories(crash_dir());
  const Target t = target(name);
  FuzzResult r;
  std::vector<Bytes> corpus;
  const fs::path dir = fs::path(rodpile::testing::source_dir()) / "tests" / "fuzz" / name;
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::set<std::string> shapes;
  std::string msg;
  // The corpus itself first: the seeds and every kept crash are regression inputs.
  for (const fs::path& f : files) {
    corpus.push_back(read_bytes(f));
    std::snprintf(g_crash_path, sizeof g_crash_path, "%s",
                  (crash_dir() / (name + "-corpus-" + f.filename().string())).c_str());
    const std::string bad = run_one(t, corpus.back(), msg);
    if (!bad.empty()) r.failures.push_back(f.string() + ": " + bad);
    shapes.insert(shape(msg));
  }
  if (corpus.empty()) {
    r.failures.push_back("no corpus in " + dir.string());
    return r;
  }
  Mutator m(seed);
  const auto t0 = std::chrono::steady_clock::now();
  std::snprintf(g_crash_path, sizeof g_crash_path, "%s", (crash_dir() / (name + "-killed")).c_str());
  while (r.inputs < max_inputs) {
    if (max_inputs == std::size_t(-1) && (r.inputs & 15) == 0 &&
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > seconds)
      break;
    Bytes in = corpus[m.below(corpus.size())];
    m.mutate(in, corpus);
    if (t.after_mutation) t.after_mutation(in, m);
    ++r.inputs;
    const std::string bad = run_one(t, in, msg);
    if (!bad.empty()) {
      const fs::path keep = crash_dir() / (name + "-" + std::to_string(r.failures.size()));
      std::ofstream(keep, std::ios::binary)
          .write(reinterpret_cast<const char*>(in.data()), static_cast<std::streamsize>(in.size()));
      r.failures.push_back(bad + " (input saved in " + keep.string() + ")");
      if (r.failures.size() >= 5) break;
      continue;
    }
    if (msg.empty()) ++r.accepted;
    if (shapes.insert(shape(msg)).second && corpus.size() < 2000) corpus.push_back(std::move(in));
  }
  r.corpus = corpus.size();
  r.shapes = shapes.size();
  return r;
}

std::size_t env_size(const char* k, std::size_t def) {
  const char* v = std::getenv(k);
  return v ? static_cast<std::size_t>(std::strtoull(v, nullptr, 10)) : def;
}
double env_double(const char* k, double def) {
  const char* v = std::getenv(k);
  return v ? std::strtod(v, nullptr) : def;
}

void check(const std::string& name, std::size_t inputs) {
  const double secs = env_double("RODPILE_FUZZ_SECONDS", 1.5);
  const FuzzResult r = fuzz(name, inputs, secs, env_size("RODPILE_FUZZ_SEED", 1));
  std::printf("fuzz %s: %zu inputs, %zu accepted, %zu refusal shapes, corpus grew to %zu\n", name.c_str(),
              r.inputs, r.accepted, r.shapes, r.corpus);
  for (const auto& f : r.failures) ADD_FAILURE() << "fuzz " << name << ": " << f;
  EXPECT_GT(r.inputs, 0u);
}

std::size_t fast_budget() { return env_size("RODPILE_FUZZ_INPUTS", std::size_t(-1)); }

}  // namespace

// Fast tier: a time budget per parser (the corpus replayed first).
TEST(FuzzParsers, ConfigToml) { check("config", fast_budget()); }
TEST(FuzzParsers, SweepSpec) { check("sweep", fast_budget()); }
TEST(FuzzParsers, StateDump) { check("dump", fast_budget()); }
TEST(FuzzParsers, ContactDump) { check("contacts", fast_budget()); }
TEST(FuzzParsers, Checkpoint) { check("checkpoint", fast_budget()); }
