#pragma once
// Small file and run helpers shared by the test suites: whole-file read and write, a fresh scratch
// folder, the tiny test column's config, and thermo.csv without its wall-clock column (the part
// that must be identical between runs).
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "config/config.hpp"
#include "core/state.hpp"
#include "test_paths.hpp"

namespace rodpile::testing {

/// The whole file (empty when it cannot be read).
inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Write `text` as the whole file.
inline void spit(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

/// An empty state for rods of backbone length `length` (d = 1, m = 1) in an open box
/// [-lbox, lbox]^3 (no periodic axis).
inline State open_box_state(double length, double lbox = 50.0) {
  State st;
  st.shape = RodShape::uniform(1.0, length, 1.0);
  st.box.lo = {-lbox, -lbox, -lbox};
  st.box.hi = {lbox, lbox, lbox};
  st.box.periodic = {false, false, false};
  return st;
}

/// TMPDIR/rodpile_test_<name>, removed with its contents (not created).
inline std::string fresh_dir(const std::string& name) {
  const std::string d = (std::filesystem::temp_directory_path() / ("rodpile_test_" + name)).string();
  std::filesystem::remove_all(d);
  return d;
}

/// tests/data/tiny.toml: a 150-rod column that runs in seconds on one core.
inline RunConfig tiny() { return parse_config_file(source_dir() + "/tests/data/tiny.toml"); }

/// A run directory's thermo.csv without the wall-clock column.
inline std::string thermo_physics(const std::string& dir) {
  std::istringstream in(slurp(dir + "/thermo.csv"));
  std::string line, out;
  while (std::getline(in, line)) out += line.substr(0, line.rfind(',')) + "\n";
  return out;
}

}  // namespace rodpile::testing
