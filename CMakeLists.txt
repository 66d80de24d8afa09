cmake_minimum_required(VERSION 3.25)
project(mpog VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Every executable lands in build/bin (or <preset build dir>/bin).
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/lib)

option(MPOG_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(MPOG_BUILD_TESTS "Build the unit and integration tests" ON)
option(MPOG_BUILD_BENCHMARKS "Build the Google Benchmark suite" ON)
# The solvers' small fixed-size matrix products vectorise far better with AVX2/FMA than with the
# x86-64 baseline (about 1.7x here). x86-64-v3 (Haswell and later) rather than native: GCC 12's
# AVX-512 intrinsics raise false -Wmaybe-uninitialized errors inside Eigen. Set empty for another CPU.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  set(MPOG_MARCH "x86-64-v3" CACHE STRING "Value of -march= for the whole build (empty: compiler default)")
else()
  set(MPOG_MARCH "" CACHE STRING "Value of -march= for the whole build (empty: compiler default)")
endif()

# ccache (Debian's, installed by deploy/install-deps.sh) when present: MPOG_CCACHE=OFF turns it
# off. base_dir is the source root, so a fresh clone in another folder hits what an earlier build
# on this machine cached; -fdebug-prefix-map keeps the -g builds' objects free of that folder too.
# The precompiled headers of the tests need the pch_defines,time_macros sloppiness (ccache docs,
# "Precompiled headers").
option(MPOG_CCACHE "Compile through ccache when it is installed" ON)
if(MPOG_CCACHE AND NOT CMAKE_CXX_COMPILER_LAUNCHER)
  find_program(MPOG_CCACHE_PROGRAM ccache NO_CACHE)
  if(MPOG_CCACHE_PROGRAM)
    set(CMAKE_CXX_COMPILER_LAUNCHER
        ${CMAKE_COMMAND} -E env CCACHE_BASEDIR=${PROJECT_SOURCE_DIR}
        CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
        ${MPOG_CCACHE_PROGRAM})
    add_compile_options(-fdebug-prefix-map=${PROJECT_SOURCE_DIR}=.)
    message(STATUS "mpog: compiling through ${MPOG_CCACHE_PROGRAM} (base_dir ${PROJECT_SOURCE_DIR})")
  else()
    message(STATUS "mpog: ccache not found: compiling without a compiler cache")
  endif()
endif()

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(NLopt 2.7 REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)

# Strict warnings on our own code only: an interface target every mpog target links privately.
add_library(mpog_warnings INTERFACE)
target_compile_options(mpog_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Werror)

if(MPOG_MARCH)
  add_compile_options(-march=${MPOG_MARCH})
endif()
# glibc's libmvec (the vector function ABI's AVX2 variants of sin and cos): the bicycle evaluates its
# three angles' sines and cosines in one call (common/bicycle.cc), where the build targets AVX2 and
# the library exists; elsewhere the scalar libm. MPOG_USE_LIBMVEC=OFF forces the scalar path.
find_library(MPOG_LIBMVEC_PATH mvec)
if(MPOG_MARCH STREQUAL "x86-64-v3" AND MPOG_LIBMVEC_PATH)
  set(_mpog_libmvec_default ON)
else()
  set(_mpog_libmvec_default OFF)
endif()
option(MPOG_USE_LIBMVEC "Vector sines and cosines from glibc's libmvec in the bicycle" ${_mpog_libmvec_default})

if(MPOG_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()

# Helper: an mpog library with the repository root as its include root ("common/lane.h"). Both
# the root and the warnings are build-tree only: the libraries exported for other projects
# (cmake/mpog_export.cmake) carry neither into their installed interface.
function(mpog_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_library(${name} STATIC ${ARG_SOURCES})
  target_include_directories(${name} PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>)
  target_link_libraries(${name} PUBLIC ${ARG_DEPS} PRIVATE $<BUILD_INTERFACE:mpog_warnings>)
  set_target_properties(${name} PROPERTIES POSITION_INDEPENDENT_CODE ON)
endfunction()

# mpog_forbid_link_deps(TARGETS t... FORBIDDEN dep...): at the end of the configure step, fails
# when a target reaches a forbidden library through its link dependencies (direct or transitive;
# a name matches a target or a plain library name). Keeps the layering (docs/design.md) a build
# rule rather than a convention.
function(mpog_forbid_link_deps)
  cmake_parse_arguments(ARG "" "" "TARGETS;FORBIDDEN" ${ARGN})
  list(JOIN ARG_FORBIDDEN "," forbidden)
  foreach(t IN LISTS ARG_TARGETS)
    set_property(GLOBAL APPEND PROPERTY MPOG_FORBID_RULES "${t}=${forbidden}")
  endforeach()
endfunction()

function(_mpog_link_closure target out_var)
  set(seen "")
  set(queue ${target})
  set(paths_${target} "${target}")
  while(queue)
    list(POP_FRONT queue t)
    if(NOT TARGET ${t})
      continue()
    endif()
    get_target_property(aliased ${t} ALIASED_TARGET)
    if(aliased)
      set(t ${aliased})
    endif()
    set(deps "")
    get_target_property(type ${t} TYPE)
    if(NOT type STREQUAL "INTERFACE_LIBRARY")
      get_target_property(direct ${t} LINK_LIBRARIES)
      if(direct)
        list(APPEND deps ${direct})
      endif()
    endif()
    get_target_property(iface ${t} INTERFACE_LINK_LIBRARIES)
    if(iface)
      list(APPEND deps ${iface})
    endif()
    foreach(d IN LISTS deps)
      string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" d "${d}")
      if(d MATCHES "^\\$<" OR d STREQUAL "")
        continue()
      endif()
      if(NOT d IN_LIST seen)
        list(APPEND seen ${d})
        list(APPEND queue ${d})
        set(paths_${d} "${paths_${t}} -> ${d}")
      endif()
    endforeach()
  endwhile()
  set(result "")
  foreach(d IN LISTS seen)
    list(APPEND result "${d}|${paths_${d}}")
  endforeach()
  set(${out_var} "${result}" PARENT_SCOPE)
endfunction()

function(mpog_check_forbidden_link_deps)
  get_property(rules GLOBAL PROPERTY MPOG_FORBID_RULES)
  foreach(rule IN LISTS rules)
    string(REPLACE "=" ";" parts "${rule}")
    list(GET parts 0 target)
    list(GET parts 1 forbidden)
    string(REPLACE "," ";" forbidden "${forbidden}")
    _mpog_link_closure(${target} closure)
    foreach(entry IN LISTS closure)
      string(REPLACE "|" ";" e "${entry}")
      list(GET e 0 dep)
      list(GET e 1 path)
      get_filename_component(dep_name "${dep}" NAME_WE)
      string(REGEX REPLACE "^lib" "" dep_name "${dep_name}")
      foreach(f IN LISTS forbidden)
        if(dep STREQUAL f OR dep_name STREQUAL f)
          message(FATAL_ERROR "mpog: ${target} must not link ${f} (layering), but does: ${path}")
        endif()
      endforeach()
    endforeach()
  endforeach()
endfunction()

function(mpog_executable name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} mpog_warnings)
endfunction()

add_subdirectory(cli)
add_subdirectory(common)
add_subdirectory(hw)
add_subdirectory(idl)
add_subdirectory(common/dds)
add_subdirectory(runtime)
add_subdirectory(nodes)
add_subdirectory(sim)
add_subdirectory(services)

if(MPOG_BUILD_TESTS)
  enable_testing()
  find_package(GTest REQUIRED)
  add_subdirectory(tests)
endif()
if(MPOG_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()

# Install: cmake --install build --prefix P puts every tool in P/bin (the benchmarks stay in the
# build tree), the configs and the example env file in <sysconfdir>/mpog (/etc/mpog for the prefix
# /usr, P/etc/mpog otherwise: cmake/mpog_install_dirs.cmake), and the QoS profiles, the scenarios
# and the systemd units in P/share/mpog. The units are generated from deploy/systemd/*.in with the
# installed paths: here for CMAKE_INSTALL_PREFIX (build/systemd/, to read), and again by the
# install step for the prefix it installs to (cmake/mpog_install_step.cmake), so --prefix P at
# install time gives units for P. deploy/install-units.sh then copies them into
# /etc/systemd/system. docs/operations.md, "Install".
include(GNUInstallDirs)
include(cmake/mpog_install_dirs.cmake)
set(MPOG_INSTALLED_TOOLS mpog-ne-farm mpog-planner mpog-tracker mpog-monitor mpog-plant mpog-sim
    mpog-toy mpog-can mpog-vesc-drive mpog-plan-replay)
install(TARGETS ${MPOG_INSTALLED_TOOLS} RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# Each tool's one-line summary: the NAME of its man page (cmake/mpog_man_pages.cmake).
set(MPOG_TOOL_SUMMARY_mpog-ne-farm "the Nash-equilibrium farm service of one car")
set(MPOG_TOOL_SUMMARY_mpog-planner "the belief and QMDP planner service of one car")
set(MPOG_TOOL_SUMMARY_mpog-tracker "the trajectory tracker service of one car (drives its VESC)")
set(MPOG_TOOL_SUMMARY_mpog-monitor "records a merge from the topics; list, echo, hz, delay, record, play")
set(MPOG_TOOL_SUMMARY_mpog-plant "the mock plant: emulated VESCs on CAN buses and the cars' dynamics")
set(MPOG_TOOL_SUMMARY_mpog-sim "in-process experiments with the game core")
set(MPOG_TOOL_SUMMARY_mpog-toy "the paper's toy game against its exact MaxEnt equilibrium")
set(MPOG_TOOL_SUMMARY_mpog-can "candump, cansend and canplayer for every CAN bus URI")
set(MPOG_TOOL_SUMMARY_mpog-vesc-drive "commands one VESC over a CAN bus")
set(MPOG_TOOL_SUMMARY_mpog-plan-replay "publishes a constant-speed plan along a lane (tests; not a planner)")
include(cmake/mpog_man_pages.cmake)
mpog_man_pages(TOOLS ${MPOG_INSTALLED_TOOLS})
install(FILES deploy/dds/mpog_qos.xml DESTINATION ${CMAKE_INSTALL_DATADIR}/mpog)
install(DIRECTORY deploy/scenarios/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mpog/scenarios
        FILES_MATCHING PATTERN "*.toml")
install(PROGRAMS deploy/install-units.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/mpog/systemd)
install(PROGRAMS deploy/security/make-pki.sh DESTINATION ${CMAKE_INSTALL_DATADIR}/mpog/security)
install(FILES LICENSE CHANGELOG.md README.md DESTINATION ${CMAKE_INSTALL_DOCDIR})
mpog_install_dirs("${CMAKE_INSTALL_PREFIX}" "${CMAKE_INSTALL_BINDIR}" "${CMAKE_INSTALL_SYSCONFDIR}"
                  "${CMAKE_INSTALL_DATADIR}")
mpog_configure_units(${PROJECT_SOURCE_DIR}/deploy/systemd ${CMAKE_BINARY_DIR}/systemd)
# The units' hardening block and the exit code they do not restart on (cmake/mpog_install_dirs.cmake).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS
  ${PROJECT_SOURCE_DIR}/deploy/systemd/hardening.inc ${PROJECT_SOURCE_DIR}/cli/exit_codes.h)
# The services' system user (deploy/systemd/mpog.sysusers; install-units.sh applies it): in
# lib/sysusers.d (not CMAKE_INSTALL_LIBDIR, which may hold a multiarch triplet), where
# systemd-sysusers reads it for the prefix /usr.
install(FILES deploy/systemd/mpog.sysusers DESTINATION lib/sysusers.d RENAME mpog.conf)
install(CODE "
set(MPOG_SOURCE_DIR \"${PROJECT_SOURCE_DIR}\")
set(MPOG_BINARY_DIR \"${CMAKE_BINARY_DIR}\")
set(MPOG_REL_BINDIR \"${CMAKE_INSTALL_BINDIR}\")
set(MPOG_REL_SYSCONFDIR \"${CMAKE_INSTALL_SYSCONFDIR}\")
set(MPOG_REL_DATADIR \"${CMAKE_INSTALL_DATADIR}\")
include(\"${PROJECT_SOURCE_DIR}/cmake/mpog_install_step.cmake\")
")

# The game core and the hardware layer for other projects: find_package(mpog) and pkg-config
# (cmake/mpog_export.cmake; docs/operations.md, "Using mpog from another project").
include(cmake/mpog_export.cmake)

# The layering rules recorded by mpog_forbid_link_deps, checked once every target exists.
mpog_check_forbidden_link_deps()
