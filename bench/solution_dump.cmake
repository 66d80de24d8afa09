# The dump's build (bench/solution_dump.cc): mpog_solution_dump_setup(TARGET) links CLI11 and
# defines MPOG_DUMP_VERSION, the tree's project version and `git describe` at configure time.
# Included by bench/CMakeLists.txt for build/bin/mpog-solution-dump, and after the project() of
# any tree of this repository (CMAKE_PROJECT_INCLUDE, set by bench/solution_delta.sh with
# MPOG_SOLUTION_DUMP_SOURCE): then it adds the target solution-delta-dump, built from that source
# with that tree's flags and its mpog_merge, once every target of the tree exists. The baseline
# (a3e09c4) has no such target of its own.
include_guard(GLOBAL)
function(mpog_solution_dump_setup target)
  find_package(CLI11 2.1 REQUIRED CONFIG)  # Debian's libcli11-dev, header-only
  find_package(Git QUIET)
  set(describe "unknown")
  if(GIT_FOUND)
    execute_process(COMMAND ${GIT_EXECUTABLE} describe --always --dirty
                    WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE describe
                    OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  endif()
  target_link_libraries(${target} PRIVATE CLI11::CLI11)
  target_compile_definitions(${target} PRIVATE
                             "MPOG_DUMP_VERSION=\"${PROJECT_VERSION} (${describe})\"")
endfunction()
if(DEFINED MPOG_SOLUTION_DUMP_SOURCE)
  function(mpog_solution_delta_dump)
    mpog_executable(solution-delta-dump SOURCES ${MPOG_SOLUTION_DUMP_SOURCE} DEPS mpog_merge)
    mpog_solution_dump_setup(solution-delta-dump)
  endfunction()
  cmake_language(DEFER DIRECTORY ${CMAKE_SOURCE_DIR} CALL mpog_solution_delta_dump)
endif()
