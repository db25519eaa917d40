# Validation against independent references (docs/validation.md): LAMMPS in the sphere limit,
# frictionless jamming of rods (Heussinger 2020), time-step convergence of a settle and of the
# l = 40 columns. The file name says the tier:
#   val_*_slow.cpp   the long forms: label "slow", run by scripts/test.sh --full only (Release);
#   val_*_short.cpp  the CI tier's validations that run in its Release pass only (each <= 60 s
#                    there, minutes under the sanitizers): label "release"; the short forms of the
#                    slow ones, and the settle against LAMMPS, which now fits whole;
#   val_*.cpp        the others: every pass, the sanitizer pass included.
# Neither of the first two kinds is built for the sanitizer pass (RODPILE_SANITIZE).
find_program(RODPILE_LAMMPS_EXE NAMES lmp lmp_serial lmp_stable DOC "LAMMPS binary for the validation tests")

file(GLOB RODPILE_VAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/val_*.cpp)
foreach(t ${RODPILE_VAL_TESTS})
  get_filename_component(name ${t} NAME_WE)
  if(name MATCHES "_slow$" AND (NOT RODPILE_SLOW_TESTS OR RODPILE_SANITIZE))
    continue()
  endif()
  if(name MATCHES "_short$" AND RODPILE_SANITIZE)
    continue()
  endif()
  add_executable(${name} ${t})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_link_libraries(${name} PRIVATE rodpile_core GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_SOURCE_DIR}/tests)
  if(RODPILE_LAMMPS_EXE)
    target_compile_definitions(${name} PRIVATE RODPILE_LAMMPS_EXE="${RODPILE_LAMMPS_EXE}")
  endif()
  gtest_add_tests(TARGET ${name} SOURCES ${t} TEST_LIST found)
  # Slow tests get an hour. The whole-workflow time-step tests (the two l = 40 ones about 10 min
  # each alone, 2 threads; the scan's corners) run alone: beside each other under ctest -j 2 their
  # spinning OpenMP threads fought for the two cores and one run took 16 min instead of 3.
  if(name MATCHES "_slow$")
    set_tests_properties(${found} PROPERTIES LABELS "validation;slow" TIMEOUT 3600 ENVIRONMENT "${RODPILE_TEST_ENV}")
    if(name STREQUAL "val_timestep_l40_slow" OR name STREQUAL "val_timestep_scan_slow")
      set_tests_properties(${found} PROPERTIES RUN_SERIAL TRUE)
    endif()
  elseif(name MATCHES "_short$")
    set_tests_properties(${found} PROPERTIES LABELS "validation;release" TIMEOUT ${RODPILE_TEST_TIMEOUT}
                                             ENVIRONMENT "${RODPILE_TEST_ENV}")
  else()
    set_tests_properties(${found} PROPERTIES LABELS "validation" TIMEOUT ${RODPILE_TEST_TIMEOUT}
                                             ENVIRONMENT "${RODPILE_TEST_ENV}")
  endif()
endforeach()
