cmake_minimum_required(VERSION 3.20)
project(rodpile VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(RODPILE_SANITIZE "Build with AddressSanitizer and UBSan" OFF)
option(RODPILE_BENCH "Build Google Benchmark kernels" ON)
option(RODPILE_NATIVE "Tune for the build machine (-march=native)" OFF)
option(RODPILE_SLOW_TESTS "Build the long validations (val_*_slow, scripts/test.sh --full)" ON)

# ccache, when installed, through the compiler launcher. Its cache lives outside the clone (its
# default, under $HOME), and base_dir makes the compiler's paths relative to the source tree, so a
# fresh clone in another folder compiles from the cache; hash_dir off lets the -g1 objects of the
# sanitizer build hit too (their debug info then names the first clone's folder). For this to
# work no absolute path may be compiled in: the tests get theirs at run time (tests/test_paths.hpp).
find_program(RODPILE_CCACHE ccache)
if(RODPILE_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${CMAKE_SOURCE_DIR}
                                  CCACHE_NOHASHDIR=true ${RODPILE_CCACHE})
endif()

find_package(OpenMP REQUIRED)
find_package(ZLIB REQUIRED)
find_package(GTest REQUIRED)
find_package(tomlplusplus QUIET)
find_package(nlohmann_json 3 REQUIRED)
find_package(Git QUIET)

# The version header, with the git hash of the sources, is written at configure time and again at
# every build (cmake/version.cmake: rewritten only when the hash changes).
set(RODPILE_VERSION_ARGS -DGIT=${GIT_EXECUTABLE} -DSRC=${CMAKE_SOURCE_DIR} -DPROJECT_VERSION=${PROJECT_VERSION}
    -DIN=${CMAKE_SOURCE_DIR}/src/core/version.hpp.in -DOUT=${CMAKE_BINARY_DIR}/generated/core/version.hpp)
execute_process(COMMAND ${CMAKE_COMMAND} ${RODPILE_VERSION_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake)
add_custom_target(rodpile_version ALL
                  COMMAND ${CMAKE_COMMAND} ${RODPILE_VERSION_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/version.cmake
                  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/core/version.hpp
                  COMMENT "git hash of the sources")

add_compile_options(-Wall -Wextra -Wpedantic -Wshadow -Wno-unknown-pragmas)
# GCC's -Wpsabi note (32-byte vectors by value changed ABI in GCC 4.6) concerns calls between
# objects built by different compilers; the lane helpers (core/simd.hpp) are inlined and never
# part of an interface. A flag rather than pragmas in the headers: template instances ignore those.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-psabi)
endif()
# No fused multiply-add contraction (GCC contracts by default in C++ whenever the target has FMA,
# e.g. with RODPILE_NATIVE): the four-lane pair kernel reproduces the scalar pair evaluation bit
# for bit only when both round every product (src/engine/pair_batch.hpp). A no-op for the
# default x86-64 baseline build, which has no FMA.
add_compile_options(-ffp-contract=off)
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  add_compile_options(-O3)
endif()
if(RODPILE_NATIVE)
  add_compile_options(-march=native)
endif()
if(RODPILE_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
  # -O1 -g1 instead of RelWithDebInfo's -O2 -g: the instrumented code compiles 2-4x faster
  # (pair_batch.cpp 105 s -> 25 s, app/analyze.cpp 109 s -> 61 s on the 2-core VM), and line
  # tables are all a sanitizer report needs for file:line. (-O2 for the vector kernels alone,
  # where an instrumented run spends three quarters of its time, ran no faster.) GCC's
  # -Wmaybe-uninitialized gives false positives on instrumented code (here inside libstdc++'s
  # <regex>).
  add_compile_options(-O1 -g1)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized)
  endif()
endif()

file(GLOB_RECURSE RODPILE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*.cpp)
# The library's includes and dependencies, for rodpile_core and the Python module's PIC copy.
function(rodpile_library name)
  add_library(${name} STATIC ${RODPILE_SOURCES})
  target_include_directories(${name} PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_BINARY_DIR}/generated)
  add_dependencies(${name} rodpile_version)
  target_link_libraries(${name} PUBLIC OpenMP::OpenMP_CXX ZLIB::ZLIB nlohmann_json::nlohmann_json)
  if(tomlplusplus_FOUND)
    target_link_libraries(${name} PUBLIC tomlplusplus::tomlplusplus)
  else()
    # Debian's libtomlplusplus-dev ships the header-only library; fall back to the include path.
    find_path(TOMLPP_INCLUDE toml++/toml.h REQUIRED)
    target_include_directories(${name} PUBLIC ${TOMLPP_INCLUDE})
  endif()
endfunction()
rodpile_library(rodpile_core)

file(GLOB RODPILE_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/app/*.cpp)
add_executable(rodpile ${RODPILE_APP_SOURCES})
target_link_libraries(rodpile PRIVATE rodpile_core)
set_target_properties(rodpile PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

enable_testing()
include(GoogleTest)
# Per-test time limits of the CI tier (scripts/test.sh): 60 s in Release, 180 s under the
# sanitizers. A check that needs longer belongs to the --full tier (label "slow", val_*_slow).
if(RODPILE_SANITIZE)
  set(RODPILE_TEST_TIMEOUT 180)
else()
  set(RODPILE_TEST_TIMEOUT 60)
endif()
# Where the tests find the sources and their scratch space: passed at run time (environment), not
# compiled in, so that objects do not depend on the clone's folder (ccache, above).
# OMP_WAIT_POLICY=passive: CTest runs two tests at once beside the niced sanitizer build, so a
# 2-thread test shares its 2 cores; libgomp's spinning threads then wait a whole time slice at
# each barrier (Runner.WholeProtocolIsThreadAndRestartInvariant: 1 s alone, 35 s beside two niced
# busy loops, past 60 s in one CI run; 0.5 s passive). No test measures speed.
set(RODPILE_OMP_WAIT "OMP_WAIT_POLICY=passive")
set(RODPILE_TEST_ENV "OMP_NUM_THREADS=2" "${RODPILE_OMP_WAIT}"
                     "RODPILE_SOURCE_DIR=${CMAKE_SOURCE_DIR}" "RODPILE_BINARY_DIR=${CMAKE_BINARY_DIR}")
file(GLOB RODPILE_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/test_*.cpp)
foreach(t ${RODPILE_TESTS})
  get_filename_component(name ${t} NAME_WE)
  add_executable(${name} ${t})
  target_link_libraries(${name} PRIVATE rodpile_core GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  # gtest_add_tests reads the TEST() names from the source at configure time (and reconfigures
  # when it changes), so the properties below can be lists, which gtest_discover_tests' PROPERTIES
  # cannot carry, and no build step has to run the executable to list its tests.
  gtest_add_tests(TARGET ${name} SOURCES ${t} TEST_LIST found)
  set_tests_properties(${found} PROPERTIES ENVIRONMENT "${RODPILE_TEST_ENV}" TIMEOUT ${RODPILE_TEST_TIMEOUT})
endforeach()
# The fuzz driver's long form (tests/test_fuzz.cpp): 10^6 inputs per parser, --full tier only.
if(RODPILE_SLOW_TESTS AND NOT RODPILE_SANITIZE)
  add_test(NAME FuzzParsers.Million COMMAND test_fuzz)
  set_tests_properties(FuzzParsers.Million PROPERTIES LABELS "slow" TIMEOUT 3600
                       ENVIRONMENT "${RODPILE_TEST_ENV};RODPILE_FUZZ_INPUTS=1000000")
endif()
# Script-level tests (CLI, third-party readers) live in tests/cli/*.sh and tests/py/*.py.
file(GLOB RODPILE_SCRIPT_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/cli/test_*.sh)
foreach(t ${RODPILE_SCRIPT_TESTS})
  get_filename_component(name ${t} NAME_WE)
  add_test(NAME cli.${name} COMMAND bash ${t} ${CMAKE_BINARY_DIR}/rodpile ${CMAKE_SOURCE_DIR})
  set_tests_properties(cli.${name} PROPERTIES TIMEOUT ${RODPILE_TEST_TIMEOUT} ENVIRONMENT "${RODPILE_OMP_WAIT}")
endforeach()
# A real single-node Slurm runs the exported job array: the Release pass only (the daemons and
# the children are not instrumented, so the sanitizer pass would test nothing more).
if(TEST cli.test_slurm)
  set_tests_properties(cli.test_slurm PROPERTIES LABELS "release")
endif()

if(RODPILE_BENCH)
  find_package(benchmark QUIET)
  if(benchmark_FOUND)
    file(GLOB RODPILE_BENCHES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/bench/bench_*.cpp)
    foreach(b ${RODPILE_BENCHES})
      get_filename_component(name ${b} NAME_WE)
      add_executable(${name} ${b})
      target_link_libraries(${name} PRIVATE rodpile_core benchmark::benchmark)
    endforeach()
  endif()
endif()
# The Python module `rodpile` (python/, docs/python.md), built with Debian's pybind11 against
# Debian's /usr/bin/python3: the first python3 on PATH may be another interpreter, without numpy.
# The module needs position-independent code, so it links a PIC copy of the library (the CLI's
# library stays as it is, and so does its speed). Not under the sanitizers: an instrumented
# module would need the sanitizer runtime preloaded into the interpreter.
option(RODPILE_PYTHON "Build the Python module (needs pybind11-dev and python3-dev)" ON)
if(RODPILE_PYTHON AND NOT RODPILE_SANITIZE)
  if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
    set(Python_EXECUTABLE /usr/bin/python3)
  endif()
  set(PYBIND11_FINDPYTHON ON)
  find_package(Python COMPONENTS Interpreter Development.Module)
  find_package(pybind11 CONFIG QUIET)
  if(Python_FOUND AND pybind11_FOUND)
    rodpile_library(rodpile_core_pic)
    set_target_properties(rodpile_core_pic PROPERTIES POSITION_INDEPENDENT_CODE ON)
    # NO_EXTRAS: no link-time optimisation (a long serial link for nothing the engine needs).
    pybind11_add_module(_rodpile NO_EXTRAS ${CMAKE_SOURCE_DIR}/python/rodpile_module.cpp)
    target_link_libraries(_rodpile PRIVATE rodpile_core_pic)
    set(RODPILE_PY_DIR ${CMAKE_BINARY_DIR}/python/rodpile)
    set_target_properties(_rodpile PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${RODPILE_PY_DIR})
    configure_file(${CMAKE_SOURCE_DIR}/python/rodpile/__init__.py.in ${RODPILE_PY_DIR}/__init__.py @ONLY)
    # Installed where Debian's python finds it: PREFIX/lib/python3.X/dist-packages, on its path
    # for the default prefix /usr/local (Python_SITEARCH would be /usr/lib/python3/dist-packages,
    # which belongs to Debian's packages).
    set(RODPILE_PYTHON_INSTALL_DIR lib/python${Python_VERSION_MAJOR}.${Python_VERSION_MINOR}/dist-packages
        CACHE STRING "Where cmake --install puts the rodpile package (relative: under the prefix)")
    install(TARGETS _rodpile LIBRARY DESTINATION ${RODPILE_PYTHON_INSTALL_DIR}/rodpile)
    install(FILES ${RODPILE_PY_DIR}/__init__.py DESTINATION ${RODPILE_PYTHON_INSTALL_DIR}/rodpile)
    # pytest, one CTest test per file, in the Release pass (label "release").
    file(GLOB RODPILE_PY_TESTS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tests/python/test_*.py)
    file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/pytest)
    foreach(t ${RODPILE_PY_TESTS})
      get_filename_component(name ${t} NAME_WE)
      # Each file its own --basetemp: CTest runs them in parallel, and pytest's shared numbered
      # temporary folders would be cleaned under each other.
      add_test(NAME python.${name} COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider
               --basetemp=${CMAKE_BINARY_DIR}/pytest/${name} ${t})
      set_tests_properties(python.${name} PROPERTIES LABELS "release" TIMEOUT ${RODPILE_TEST_TIMEOUT}
                           ENVIRONMENT "${RODPILE_TEST_ENV};PYTHONPATH=${CMAKE_BINARY_DIR}/python;RODPILE=${CMAKE_BINARY_DIR}/rodpile")
    endforeach()
  else()
    message(STATUS "rodpile: pybind11 or Python's development files not found: no Python module "
                   "(scripts/setup.sh installs pybind11-dev and python3-dev)")
  endif()
endif()

add_subdirectory(bench)
add_subdirectory(tests/validation)
