# Writes the version header OUT from IN with the engine's git hash (below), at every build
# (not only at configure time), so that every run records the engine that made it; "-dirty" marks
# a build from a tree with uncommitted changes. configure_file rewrites OUT only when it changes,
# so an unchanged hash rebuilds nothing.
set(RODPILE_GIT_HASH "unknown")
if(GIT AND EXISTS "${SRC}/.git")
  # The engine's hash: the last commit that changed what the executable computes (its sources and
  # build files), not HEAD, so that commits of docs, scripts or results do not make a long run
  # resumed across them look like one run by two engines (summary.json "engines").
  execute_process(COMMAND ${GIT} log -1 --format=%h -- src app CMakeLists.txt cmake WORKING_DIRECTORY ${SRC}
                  OUTPUT_VARIABLE RODPILE_GIT_HASH OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  execute_process(COMMAND ${GIT} diff --quiet HEAD -- src app CMakeLists.txt cmake WORKING_DIRECTORY ${SRC}
                  RESULT_VARIABLE dirty ERROR_QUIET)
  if(RODPILE_GIT_HASH STREQUAL "")
    set(RODPILE_GIT_HASH "unknown")
  elseif(NOT dirty EQUAL 0)
    string(APPEND RODPILE_GIT_HASH "-dirty")
  endif()
endif()
configure_file(${IN} ${OUT} @ONLY)
