# The part of cmake --install that depends on the install prefix (CMakeLists.txt includes it
# through install(CODE)): the prefix is only known now (cmake --install build --prefix P), so the
# config directory and the units' paths are worked out here, for P. Set by CMakeLists.txt before
# the include: MPOG_SOURCE_DIR, MPOG_BINARY_DIR, MPOG_REL_BINDIR, MPOG_REL_SYSCONFDIR,
# MPOG_REL_DATADIR (GNUInstallDirs' CMAKE_INSTALL_BINDIR, ... of the configure step). DESTDIR
# applies as to every other file (file(INSTALL)). docs/operations.md, "Install".
cmake_policy(PUSH)
cmake_policy(VERSION 3.25)
include("${MPOG_SOURCE_DIR}/cmake/mpog_install_dirs.cmake")
mpog_install_dirs("${CMAKE_INSTALL_PREFIX}" "${MPOG_REL_BINDIR}" "${MPOG_REL_SYSCONFDIR}"
                  "${MPOG_REL_DATADIR}")

# The configs: <sysconfdir>/mpog (/etc/mpog for the prefix /usr).
file(GLOB mpog_configs "${MPOG_SOURCE_DIR}/deploy/config/*.conf")
file(INSTALL DESTINATION "${MPOG_CONFDIR}" TYPE FILE FILES ${mpog_configs})

# The units with this prefix's paths (generated in the build tree, installed, removed), and the
# example env file next to the configs. One directory per DESTDIR and prefix: two installs from one
# build tree at once (tests) do not share it.
string(MD5 mpog_dest_hash "$ENV{DESTDIR}|${CMAKE_INSTALL_PREFIX}")
string(SUBSTRING "${mpog_dest_hash}" 0 12 mpog_dest_hash)
set(mpog_units_out "${MPOG_BINARY_DIR}/systemd/install-${mpog_dest_hash}")
file(REMOVE_RECURSE "${mpog_units_out}")
mpog_configure_units("${MPOG_SOURCE_DIR}/deploy/systemd" "${mpog_units_out}")
file(GLOB mpog_units "${mpog_units_out}/*.service" "${mpog_units_out}/*.target")
file(INSTALL DESTINATION "${MPOG_PKGDATADIR}/systemd" TYPE FILE FILES ${mpog_units})
file(INSTALL DESTINATION "${MPOG_CONFDIR}" TYPE FILE FILES "${mpog_units_out}/car.env.example")
file(REMOVE_RECURSE "${mpog_units_out}")
message(STATUS "mpog: binaries in ${MPOG_FULL_BINDIR}, configs in ${MPOG_CONFDIR}, "
               "QoS XML, scenarios and units in ${MPOG_PKGDATADIR}")
cmake_policy(POP)
