# cli/: the command-line convention of every executable on CLI11 (cli/app.h), the exit codes
# (cli/exit_codes.h) and the version (cli/version.h; version.cc generated at every build by
# cmake/mpog_version.cmake with `git describe`).
find_package(CLI11 2.1 REQUIRED CONFIG)
set(MPOG_VERSION_CC ${CMAKE_CURRENT_BINARY_DIR}/version.cc)
add_custom_target(mpog_version_cc
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DVERSION=${PROJECT_VERSION}
          -DIN=${CMAKE_CURRENT_SOURCE_DIR}/version.cc.in -DOUT=${MPOG_VERSION_CC}
          -P ${PROJECT_SOURCE_DIR}/cmake/mpog_version.cmake
  BYPRODUCTS ${MPOG_VERSION_CC}
  COMMENT "mpog: version.cc (git describe)" VERBATIM)
mpog_library(mpog_cli SOURCES app.cc ${MPOG_VERSION_CC} DEPS CLI11::CLI11)
add_dependencies(mpog_cli mpog_version_cc)
