# Writes the version header OUT from IN with the source tree's current git hash, at every build
# (not only at configure time), so that every run records the engine that made it; "-dirty" marks
# a build from a tree with uncommitted changes. configure_file rewrites OUT only when it changes,
# so an unchanged hash rebuilds nothing.
set(RODPILE_GIT_HASH "unknown")
if(GIT AND EXISTS "${SRC}/.git")
  execute_process(COMMAND ${GIT} rev-parse --short HEAD WORKING_DIRECTORY ${SRC}
                  OUTPUT_VARIABLE RODPILE_GIT_HASH OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  execute_process(COMMAND ${GIT} diff --quiet HEAD -- src app WORKING_DIRECTORY ${SRC}
                  RESULT_VARIABLE dirty ERROR_QUIET)
  if(RODPILE_GIT_HASH STREQUAL "")
    set(RODPILE_GIT_HASH "unknown")
  elseif(NOT dirty EQUAL 0)
    string(APPEND RODPILE_GIT_HASH "-dirty")
  endif()
endif()
configure_file(${IN} ${OUT} @ONLY)
