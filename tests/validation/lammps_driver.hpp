#pragma once
// Small driver for the LAMMPS cross-checks (docs/validation.md): locate the binary, write a data
// file of spheres, run one of our input scripts under a wall-clock timeout, read a text dump back.
// Header-only so that each validation executable can include it without another library.
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "core/vec3.hpp"
#include "test_paths.hpp"

namespace rodpile::validation {

namespace fs = std::filesystem;

/// One sphere as LAMMPS sees it (atom_style sphere, diameter 1, mass 1).
struct LmpAtom {
  long id = 0;
  Vec3 x, v, w;  ///< position, velocity, angular velocity
};

/// The LAMMPS executable: $RODPILE_LAMMPS if set, else the one CMake found, else the first of
/// lmp, lmp_serial, lmp_stable on PATH. Empty when there is none.
inline std::string lammps_binary() {
  if (const char* e = std::getenv("RODPILE_LAMMPS"); e && *e) return e;
#ifdef RODPILE_LAMMPS_EXE
  if (fs::exists(RODPILE_LAMMPS_EXE)) return RODPILE_LAMMPS_EXE;
#endif
  for (const char* name : {"lmp", "lmp_serial", "lmp_stable"}) {
    const std::string cmd = std::string("command -v ") + name + " 2>/dev/null";
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) continue;
    char buf[4096] = {0};
    const bool got = std::fgets(buf, sizeof buf, p) != nullptr;
    pclose(p);
    if (!got) continue;
    std::string s(buf);
    while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
    if (!s.empty()) return s;
  }
  return {};
}

/// A fresh scratch directory under the build tree.
inline fs::path scratch_dir(const std::string& name) {
  const fs::path d = fs::path(rodpile::testing::binary_dir()) / "validation_tmp" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

inline fs::path lammps_script(const std::string& name) {
  return fs::path(rodpile::testing::source_dir()) / "tests" / "validation" / "lammps" / name;
}

/// Box [lo, hi] per axis and the atoms; diameter 1 and density 6/pi (mass 1; the scripts also
/// `set` the mass to exactly 1).
inline void write_sphere_data(const fs::path& file, const Vec3& lo, const Vec3& hi,
                              const std::vector<LmpAtom>& atoms) {
  std::ofstream o(file);
  o.precision(17);
  o << "rodpile validation: spheres of diameter 1 and mass 1\n\n"
    << atoms.size() << " atoms\n1 atom types\n\n"
    << lo.x << " " << hi.x << " xlo xhi\n"
    << lo.y << " " << hi.y << " ylo yhi\n"
    << lo.z << " " << hi.z << " zlo zhi\n\nAtoms # sphere\n\n";
  const double density = 6.0 / 3.14159265358979323846;
  for (const LmpAtom& a : atoms)
    o << a.id << " 1 1.0 " << density << " " << a.x.x << " " << a.x.y << " " << a.x.z << "\n";
  o << "\nVelocities\n\n";
  for (const LmpAtom& a : atoms)
    o << a.id << " " << a.v.x << " " << a.v.y << " " << a.v.z << " " << a.w.x << " " << a.w.y << " " << a.w.z
      << "\n";
}

struct LmpRun {
  int rc = -1;
  std::string screen;  ///< tail of the screen output, for failure messages
};

/// Run `lmp -in script -var k v ...` in dir with a timeout. Screen output goes to dir/screen.txt.
inline LmpRun run_lammps(const std::string& exe, const fs::path& dir, const fs::path& script,
                         const std::vector<std::pair<std::string, std::string>>& vars, int timeout_s) {
  std::ostringstream cmd;
  cmd << "cd '" << dir.string() << "' && OMP_NUM_THREADS=1 timeout " << timeout_s << " '" << exe << "' -in '"
      << script.string() << "' -log log.lammps -screen screen.txt -nocite";
  for (const auto& [k, v] : vars) cmd << " -var " << k << " '" << v << "'";
  cmd << " > /dev/null 2>&1";
  LmpRun r;
  const int status = std::system(cmd.str().c_str());
  r.rc = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  std::ifstream in(dir / "screen.txt");
  std::stringstream ss;
  ss << in.rdbuf();
  r.screen = ss.str();
  if (r.screen.size() > 2000) r.screen = r.screen.substr(r.screen.size() - 2000);
  return r;
}

/// Read a dump written with `id x y z vx vy vz omegax omegay omegaz`, sorted by id.
inline std::vector<LmpAtom> read_dump(const fs::path& file) {
  std::ifstream in(file);
  std::string line;
  std::vector<LmpAtom> atoms;
  bool body = false;
  while (std::getline(in, line)) {
    if (line.rfind("ITEM: ATOMS", 0) == 0) {
      body = true;
      continue;
    }
    if (line.rfind("ITEM:", 0) == 0) {
      body = false;
      continue;
    }
    if (!body) continue;
    std::istringstream ls(line);
    LmpAtom a;
    ls >> a.id >> a.x.x >> a.x.y >> a.x.z >> a.v.x >> a.v.y >> a.v.z >> a.w.x >> a.w.y >> a.w.z;
    if (ls) atoms.push_back(a);
  }
  std::sort(atoms.begin(), atoms.end(), [](const LmpAtom& a, const LmpAtom& b) { return a.id < b.id; });
  return atoms;
}

inline std::string fmt(double x) {
  std::ostringstream o;
  o.precision(17);
  o << x;
  return o.str();
}

}  // namespace rodpile::validation
