# cmake -DIN=common/x.h -DOUT=build/include/mpog/common/x.h -P mpog_public_header.cmake: the
# installed copy of a public header (cmake/mpog_export.cmake). Its includes of mpog headers,
# "common/check.h" in the tree, become <mpog/common/check.h>: the installed headers resolve one
# another from PREFIX/include alone. Anything else included in quotes is an error naming it.
cmake_policy(VERSION 3.25)
file(READ "${IN}" text)
string(REGEX REPLACE "#include \"((common|hw)/[A-Za-z0-9_]+\\.h)\"" "#include <mpog/\\1>" text
                     "${text}")
string(REGEX MATCH "#[ \t]*include[ \t]*\"[^\"]*\"" left "${text}")
if(left)
  message(FATAL_ERROR "mpog: ${IN}: ${left} is not an mpog header of common/ or hw/: "
                      "the installed header could not resolve it")
endif()
file(WRITE "${OUT}.tmp" "${text}")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUT}.tmp")
