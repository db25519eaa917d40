#pragma once
// The source tree and the build tree of a test run, read from the environment that CTest sets
// (CMakeLists.txt, RODPILE_TEST_ENV) instead of compiled-in paths, so that the test objects do not
// depend on the clone's folder and a fresh clone compiles them from ccache. Running a test
// executable by hand needs the two variables too, e.g.
//   RODPILE_SOURCE_DIR=$PWD RODPILE_BINARY_DIR=$PWD/build build/test_io
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace rodpile::testing {

/// The value of the environment variable `name`; throws (naming it) when unset or empty.
inline std::string required_env(const char* name) {
  const char* v = std::getenv(name);
  if (v == nullptr || *v == '\0')
    throw std::runtime_error(std::string(name) +
                             " is not set: run the tests through ctest, or set it to the source "
                             "(RODPILE_SOURCE_DIR) or build (RODPILE_BINARY_DIR) folder");
  return v;
}

/// The repository's root folder (examples/, docs/, scripts/, tests/data/).
inline std::string source_dir() { return required_env("RODPILE_SOURCE_DIR"); }

/// The build folder (the rodpile executable, scratch output of the tests).
inline std::string binary_dir() { return required_env("RODPILE_BINARY_DIR"); }

}  // namespace rodpile::testing
