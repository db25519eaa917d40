# Whole-run benchmark driver (no Google Benchmark needed) and the CI smoke test of
# bench/run_bench.sh. The Google Benchmark kernels bench/bench_*.cpp are built by the root file.
add_executable(rodpile_bench whole_run.cpp)
target_link_libraries(rodpile_bench PRIVATE rodpile_core)
set_target_properties(rodpile_bench PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

add_test(NAME bench.quick COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/run_bench.sh --quick --build ${CMAKE_BINARY_DIR})
set_tests_properties(bench.quick PROPERTIES LABELS bench TIMEOUT ${RODPILE_TEST_TIMEOUT})
