# The game core and the hardware layer as a package for other projects (CMakeLists.txt includes
# this after every target exists). cmake --install build --prefix P installs:
#   P/include/mpog/common/*.h, P/include/mpog/hw/*.h   the public headers: #include <mpog/common/ilqr.h>
#   P/lib/libmpog_*.a                                  the libraries, static (PIC) as in the build
#   P/lib/cmake/mpog/                                  find_package(mpog): targets mpog::<name>
#   P/lib/pkgconfig/mpog.pc                            pkg-config --cflags --libs mpog
# all in the install component "dev" (cmake --install build --component dev: these only; a plain
# cmake --install installs every component).
# In the tree a header includes its neighbours as "common/check.h" (the repository root is the
# include root); the installed copy of each header says <mpog/common/check.h> instead (rewritten
# at build time by cmake/mpog_public_header.cmake), so P/include is the one include directory a
# user needs and no bare common/ or hw/ lands on their include path. docs/operations.md, "Using
# mpog from another project".
include(CMakePackageConfigHelpers)

# The exported libraries, each one before the libraries it links (the order of mpog.pc's Libs:
# checked below). The game core: checks, lanes, the bicycle, the game types with iLQR, the MaxEnt
# LQ game, the modes and QMDP (header templates, instantiated for the merge in mpog_merge), the
# thread pool the modes are solved on, the two-car merge, games of N cars, the strategies, and the
# belief and QMDP planner. The hardware layer: the CAN frame / cannelloni / VESC codecs, the CAN
# bus with its backends, the VESC client. Scenario files (toml++), the NLopt OCP cross-check, the
# toy games, the DDS layer, the nodes and the services are not exported.
set(MPOG_EXPORTED_LIBRARIES
    mpog_planner mpog_strategy mpog_cars mpog_merge mpog_thread_pool mpog_dynamics mpog_geometry
    mpog_game mpog_vesc_client mpog_can_bus mpog_hw_codec mpog_check)
# Their public headers (what the libraries' interfaces and the header-only templates need; the
# *_impl.h files are the explicit instantiations' and hw/can_backends.h, hw/posix_io.h are internal
# to hw/). Every mpog header one of them includes must be in this list: checked below.
set(MPOG_EXPORTED_HEADERS
    common/belief.h common/bicycle.h common/block_ops.h common/box_qp.h common/car_game.h
    common/car_problem.h common/check.h common/clock.h common/game.h common/ilq_games.h
    common/ilqr.h common/lane.h common/limits.h common/lq_game.h common/merge.h common/modes.h
    common/orders.h common/planner.h common/potential_game.h common/qmdp.h common/strategy.h
    common/thread_pool.h common/vehicle.h
    hw/can_bus.h hw/can_frame.h hw/can_log.h hw/cannelloni.h hw/vesc.h hw/vesc_client.h)

# The link order: every mpog library a library links comes after it in MPOG_EXPORTED_LIBRARIES,
# and is exported itself (a static archive needs what it links in the consumer's link line).
set(_mpog_position 0)
foreach(lib IN LISTS MPOG_EXPORTED_LIBRARIES)
  get_target_property(deps ${lib} LINK_LIBRARIES)
  foreach(dep IN LISTS deps)
    if(dep MATCHES "^mpog_")
      list(FIND MPOG_EXPORTED_LIBRARIES ${dep} at)
      if(at EQUAL -1)
        message(FATAL_ERROR "mpog export: ${lib} links ${dep}, which is not exported "
                            "(MPOG_EXPORTED_LIBRARIES in cmake/mpog_export.cmake)")
      elseif(at LESS_EQUAL _mpog_position)
        message(FATAL_ERROR "mpog export: ${lib} links ${dep}, listed before it in "
                            "MPOG_EXPORTED_LIBRARIES (the link order of mpog.pc)")
      endif()
    endif()
  endforeach()
  math(EXPR _mpog_position "${_mpog_position} + 1")
endforeach()

# None of them reaches what is internal to the build (mpog_forbid_link_deps, CMakeLists.txt): the
# mpog_* check above covers the project's own libraries, this the outside ones.
mpog_forbid_link_deps(TARGETS ${MPOG_EXPORTED_LIBRARIES}
  FORBIDDEN fastrtps fastcdr spdlog::spdlog spdlog CLI11::CLI11 tomlplusplus::tomlplusplus)

# The headers: each one's mpog includes are exported too; the installed copy is generated into
# build/include/mpog/ at build time (rewritten includes) and installed from there.
set(_mpog_header_outputs "")
foreach(h IN LISTS MPOG_EXPORTED_HEADERS)
  file(STRINGS "${PROJECT_SOURCE_DIR}/${h}" includes REGEX "^[ \t]*#[ \t]*include[ \t]*\"")
  foreach(line IN LISTS includes)
    string(REGEX REPLACE "^[^\"]*\"([^\"]+)\".*$" "\\1" inc "${line}")
    if(NOT inc IN_LIST MPOG_EXPORTED_HEADERS)
      message(FATAL_ERROR "mpog export: ${h} includes \"${inc}\", which is not exported "
                          "(MPOG_EXPORTED_HEADERS in cmake/mpog_export.cmake)")
    endif()
  endforeach()
  set(out "${PROJECT_BINARY_DIR}/include/mpog/${h}")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${CMAKE_COMMAND} -DIN=${PROJECT_SOURCE_DIR}/${h} -DOUT=${out}
            -P ${PROJECT_SOURCE_DIR}/cmake/mpog_public_header.cmake
    DEPENDS "${PROJECT_SOURCE_DIR}/${h}" "${PROJECT_SOURCE_DIR}/cmake/mpog_public_header.cmake"
    COMMENT "mpog: public header mpog/${h}" VERBATIM)
  list(APPEND _mpog_header_outputs "${out}")
  get_filename_component(dir "${h}" DIRECTORY)
  install(FILES "${out}" DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/mpog/${dir}" COMPONENT dev)
endforeach()
add_custom_target(mpog_public_headers ALL DEPENDS ${_mpog_header_outputs})

# What a consumer must compile and link with to match the archives: their -march (the Eigen types
# in the headers change alignment, hence layout, with AVX: a consumer built for the baseline would
# disagree with the libraries about its own structs) and, in a sanitizer build, the sanitizers'
# flags and runtime. Installed interface only: the build tree has them globally already.
set(MPOG_EXPORT_COMPILE_OPTIONS "")
set(MPOG_EXPORT_LINK_OPTIONS "")
if(MPOG_MARCH)
  list(APPEND MPOG_EXPORT_COMPILE_OPTIONS -march=${MPOG_MARCH})
endif()
if(MPOG_SANITIZE)
  list(APPEND MPOG_EXPORT_COMPILE_OPTIONS -fsanitize=address,undefined -fno-omit-frame-pointer)
  list(APPEND MPOG_EXPORT_LINK_OPTIONS -fsanitize=address,undefined)
endif()

foreach(lib IN LISTS MPOG_EXPORTED_LIBRARIES)
  string(REGEX REPLACE "^mpog_" "" name ${lib})
  set_target_properties(${lib} PROPERTIES EXPORT_NAME ${name})
  add_library(mpog::${name} ALIAS ${lib})
  target_include_directories(${lib} INTERFACE $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
  target_compile_features(${lib} INTERFACE cxx_std_${CMAKE_CXX_STANDARD})
  target_compile_options(${lib} INTERFACE "$<INSTALL_INTERFACE:${MPOG_EXPORT_COMPILE_OPTIONS}>")
  target_link_options(${lib} INTERFACE "$<INSTALL_INTERFACE:${MPOG_EXPORT_LINK_OPTIONS}>")
endforeach()

install(TARGETS ${MPOG_EXPORTED_LIBRARIES} EXPORT mpogTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR} COMPONENT dev)
set(MPOG_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/mpog)
install(EXPORT mpogTargets NAMESPACE mpog:: DESTINATION ${MPOG_CMAKE_DIR} COMPONENT dev)
configure_package_config_file(cmake/mpogConfig.cmake.in ${PROJECT_BINARY_DIR}/mpogConfig.cmake
                              INSTALL_DESTINATION ${MPOG_CMAKE_DIR})
# 0.x: a minor version may change the interface (SameMinorVersion: 0.1 takes 0.1.z only).
write_basic_package_version_file(${PROJECT_BINARY_DIR}/mpogConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/mpogConfig.cmake ${PROJECT_BINARY_DIR}/mpogConfigVersion.cmake
        DESTINATION ${MPOG_CMAKE_DIR} COMPONENT dev)

# mpog.pc names absolute paths under the prefix of the install step (cmake --install --prefix P
# sets it then, not at configure time): generated by cmake/mpog_pkgconfig_step.cmake during the
# install, from cmake/mpog.pc.in and what is known here.
list(TRANSFORM MPOG_EXPORTED_LIBRARIES REPLACE "^mpog_" "-lmpog_" OUTPUT_VARIABLE _mpog_pc_libs)
list(JOIN _mpog_pc_libs " " _mpog_pc_libs)
list(JOIN MPOG_EXPORT_COMPILE_OPTIONS " " _mpog_pc_cflags)
set(_mpog_pc_ldflags ${MPOG_EXPORT_LINK_OPTIONS})
if(MPOG_USE_LIBMVEC)
  list(APPEND _mpog_pc_ldflags -lmvec)  # mpog_dynamics's (common/CMakeLists.txt)
endif()
list(JOIN _mpog_pc_ldflags " " _mpog_pc_ldflags)
install(CODE "
set(MPOG_PC_IN \"${PROJECT_SOURCE_DIR}/cmake/mpog.pc.in\")
set(MPOG_PC_OUT_DIR \"${PROJECT_BINARY_DIR}/pkgconfig\")
set(MPOG_REL_LIBDIR \"${CMAKE_INSTALL_LIBDIR}\")
set(MPOG_REL_INCLUDEDIR \"${CMAKE_INSTALL_INCLUDEDIR}\")
set(MPOG_PC_VERSION \"${PROJECT_VERSION}\")
set(MPOG_PC_LIBS \"${_mpog_pc_libs}\")
set(MPOG_PC_CFLAGS \"${_mpog_pc_cflags}\")
set(MPOG_PC_LDFLAGS \"${_mpog_pc_ldflags}\")
include(\"${PROJECT_SOURCE_DIR}/cmake/mpog_pkgconfig_step.cmake\")
" COMPONENT dev)
