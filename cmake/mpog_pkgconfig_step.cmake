# The part of cmake --install that writes mpog.pc (cmake/mpog_export.cmake includes it through
# install(CODE)): its paths are absolute under the prefix this install step was given
# (cmake --install build --prefix P), which the configure step does not know. Set before the
# include: MPOG_PC_IN, MPOG_PC_OUT_DIR, MPOG_REL_LIBDIR, MPOG_REL_INCLUDEDIR (GNUInstallDirs'
# CMAKE_INSTALL_LIBDIR and _INCLUDEDIR: relative to the prefix, or absolute), MPOG_PC_VERSION,
# MPOG_PC_LIBS, MPOG_PC_CFLAGS, MPOG_PC_LDFLAGS. DESTDIR applies as to every other file.
cmake_policy(PUSH)
cmake_policy(VERSION 3.25)
string(REGEX REPLACE "/+$" "" MPOG_PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
if(MPOG_PC_PREFIX STREQUAL "")
  set(MPOG_PC_PREFIX "/")
endif()
foreach(kind LIBDIR INCLUDEDIR)
  if(IS_ABSOLUTE "${MPOG_REL_${kind}}")
    set(MPOG_PC_${kind} "${MPOG_REL_${kind}}")
  else()
    string(REGEX REPLACE "/+$" "" p "${CMAKE_INSTALL_PREFIX}")
    set(MPOG_PC_${kind} "${p}/${MPOG_REL_${kind}}")
  endif()
endforeach()
# One file per DESTDIR and prefix: two installs from one build tree at once do not share it.
string(MD5 mpog_pc_hash "$ENV{DESTDIR}|${CMAKE_INSTALL_PREFIX}")
string(SUBSTRING "${mpog_pc_hash}" 0 12 mpog_pc_hash)
set(mpog_pc_out "${MPOG_PC_OUT_DIR}/install-${mpog_pc_hash}/mpog.pc")
configure_file("${MPOG_PC_IN}" "${mpog_pc_out}" @ONLY)
if(IS_ABSOLUTE "${MPOG_REL_LIBDIR}")
  set(mpog_pc_dest "${MPOG_REL_LIBDIR}/pkgconfig")
else()
  set(mpog_pc_dest "${CMAKE_INSTALL_PREFIX}/${MPOG_REL_LIBDIR}/pkgconfig")
endif()
file(INSTALL DESTINATION "${mpog_pc_dest}" TYPE FILE FILES "${mpog_pc_out}")
file(REMOVE_RECURSE "${MPOG_PC_OUT_DIR}/install-${mpog_pc_hash}")
cmake_policy(POP)
