# Validation against independent references (docs/validation.md): LAMMPS in the sphere limit,
# frictionless jamming of rods (Heussinger 2020), time-step convergence of a settle.
# Executables named val_*_slow carry the CTest label "slow" (excluded from the ASan pass).
find_program(RODPILE_LAMMPS_EXE NAMES lmp lmp_serial lmp_stable DOC "LAMMPS binary for the validation tests")

file(GLOB RODPILE_VAL_TESTS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/val_*.cpp)
foreach(t ${RODPILE_VAL_TESTS})
  get_filename_component(name ${t} NAME_WE)
  add_executable(${name} ${t})
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})
  target_link_libraries(${name} PRIVATE rodpile_core GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE RODPILE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                             RODPILE_BINARY_DIR="${CMAKE_BINARY_DIR}")
  if(RODPILE_LAMMPS_EXE)
    target_compile_definitions(${name} PRIVATE RODPILE_LAMMPS_EXE="${RODPILE_LAMMPS_EXE}")
  endif()
  # gtest_add_tests scans the TEST() macros at configure time, so the labels can be set on the
  # known test names (a ;-list does not survive gtest_discover_tests' PROPERTIES).
  gtest_add_tests(TARGET ${name} SOURCES ${t} TEST_LIST found)
  # Slow tests get an hour. The two l = 40 time-step tests (about 10 min each alone, 2 threads) run
  # alone: beside each other under ctest -j 2 their spinning OpenMP threads fought for the two
  # cores and one run took 16 min instead of 3.
  if(name MATCHES "_slow$")
    set_tests_properties(${found} PROPERTIES LABELS "validation;slow" TIMEOUT 3600 ENVIRONMENT "OMP_NUM_THREADS=2")
    if(name STREQUAL "val_timestep_l40_slow")
      set_tests_properties(${found} PROPERTIES RUN_SERIAL TRUE)
    endif()
  else()
    set_tests_properties(${found} PROPERTIES LABELS "validation" TIMEOUT 300 ENVIRONMENT "OMP_NUM_THREADS=2")
  endif()
endforeach()
