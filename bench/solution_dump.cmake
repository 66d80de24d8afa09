# Included after the project() of any tree of this repository (CMAKE_PROJECT_INCLUDE, set by
# bench/solution_delta.sh): adds the target solution-delta-dump, built from
# MPOG_SOLUTION_DUMP_SOURCE with that tree's flags and its mpog_merge, once every target of the
# tree exists. The baseline (a3e09c4) has no such target of its own.
include_guard(GLOBAL)
function(mpog_solution_delta_dump)
  find_package(CLI11 2.1 REQUIRED CONFIG)  # its options (Debian's libcli11-dev, header-only)
  mpog_executable(solution-delta-dump SOURCES ${MPOG_SOLUTION_DUMP_SOURCE} DEPS mpog_merge)
  target_link_libraries(solution-delta-dump PRIVATE CLI11::CLI11)
endfunction()
cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL mpog_solution_delta_dump)
