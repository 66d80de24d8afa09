# Where mpog's files go for an install prefix, and the systemd units generated with those paths.
# Included twice: by the configure step (CMakeLists.txt: the units for CMAKE_INSTALL_PREFIX, in the
# build tree) and by the install step (cmake --install build --prefix P: the same for P, then
# installed). docs/operations.md, "Install".

# The install step runs as a script, where the policies would be CMake 2.x's (CMP0054: a quoted
# "sysconfdir" in if() would be dereferenced): the functions below keep this version's.
cmake_policy(PUSH)
cmake_policy(VERSION 3.25)

# mpog_install_dirs(PREFIX BINDIR SYSCONFDIR DATADIR): BINDIR, SYSCONFDIR and DATADIR as
# GNUInstallDirs holds them (CMAKE_INSTALL_BINDIR, ...: relative to the prefix, or absolute).
# Sets in the caller's scope the absolute MPOG_FULL_BINDIR, MPOG_FULL_SYSCONFDIR, MPOG_FULL_DATADIR,
# MPOG_CONFDIR (<sysconfdir>/mpog: the configs and the env files) and MPOG_PKGDATADIR
# (<datadir>/mpog: the QoS XML, the scenarios, the units).
# The sysconfdir follows GNUInstallDirs' CMAKE_INSTALL_FULL_SYSCONFDIR for the prefixes /usr and /
# (/etc) and for any other prefix (PREFIX/etc), with one exception: GNUInstallDirs gives /etc/opt/PKG
# for /opt/PKG, mpog keeps PREFIX/etc there too (/opt/mpog/etc/mpog, its documented layout). An
# absolute SYSCONFDIR (-DCMAKE_INSTALL_SYSCONFDIR=/etc/opt/mpog) is taken as it is.
function(mpog_install_dirs prefix bindir sysconfdir datadir)
  string(REGEX REPLACE "/+$" "" p "${prefix}")  # "/usr/" -> "/usr", "/" -> ""
  foreach(kind bindir sysconfdir datadir)
    if(IS_ABSOLUTE "${${kind}}")
      set(full_${kind} "${${kind}}")
    elseif(kind STREQUAL "sysconfdir" AND (p STREQUAL "/usr" OR p STREQUAL ""))
      set(full_${kind} "/${${kind}}")
    else()
      set(full_${kind} "${p}/${${kind}}")
    endif()
  endforeach()
  set(MPOG_FULL_BINDIR "${full_bindir}" PARENT_SCOPE)
  set(MPOG_FULL_SYSCONFDIR "${full_sysconfdir}" PARENT_SCOPE)
  set(MPOG_FULL_DATADIR "${full_datadir}" PARENT_SCOPE)
  set(MPOG_CONFDIR "${full_sysconfdir}/mpog" PARENT_SCOPE)
  set(MPOG_PKGDATADIR "${full_datadir}/mpog" PARENT_SCOPE)
endfunction()

# mpog_configure_units(TEMPLATE_DIR OUT_DIR): every TEMPLATE_DIR/*.in (the units and the example
# env file) into OUT_DIR without its .in, @MPOG_FULL_BINDIR@, @MPOG_CONFDIR@, @MPOG_PKGDATADIR@
# replaced (call mpog_install_dirs first), @MPOG_UNIT_HARDENING@ by TEMPLATE_DIR/hardening.inc (the
# services' one hardening block) and @MPOG_EXIT_USAGE@ by cli/exit_codes.h's kExitUsage; the files
# without paths (the target) copied. Sets MPOG_UNIT_FILES in the caller's scope: the generated
# files.
function(mpog_configure_units template_dir out_dir)
  get_filename_component(exit_codes "${template_dir}/../../cli/exit_codes.h" ABSOLUTE)
  file(STRINGS "${exit_codes}" usage_line REGEX "constexpr int kExitUsage = [0-9]+;")
  string(REGEX REPLACE ".*kExitUsage = ([0-9]+).*" "\\1" MPOG_EXIT_USAGE "${usage_line}")
  if(NOT MPOG_EXIT_USAGE MATCHES "^[0-9]+$")
    message(FATAL_ERROR "mpog: no 'constexpr int kExitUsage = N;' in ${exit_codes}")
  endif()
  file(READ "${template_dir}/hardening.inc" MPOG_UNIT_HARDENING)
  string(REGEX REPLACE "\n$" "" MPOG_UNIT_HARDENING "${MPOG_UNIT_HARDENING}")
  string(CONFIGURE "${MPOG_UNIT_HARDENING}" MPOG_UNIT_HARDENING @ONLY)
  file(GLOB templates "${template_dir}/*.in")
  file(GLOB plain "${template_dir}/*.target")
  set(out "")
  foreach(t IN LISTS templates)
    get_filename_component(name "${t}" NAME)
    string(REGEX REPLACE "\\.in$" "" name "${name}")
    configure_file("${t}" "${out_dir}/${name}" @ONLY)
    list(APPEND out "${out_dir}/${name}")
  endforeach()
  foreach(f IN LISTS plain)
    get_filename_component(name "${f}" NAME)
    configure_file("${f}" "${out_dir}/${name}" COPYONLY)
    list(APPEND out "${out_dir}/${name}")
  endforeach()
  set(MPOG_UNIT_FILES "${out}" PARENT_SCOPE)
endfunction()

cmake_policy(POP)
