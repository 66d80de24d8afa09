# cmake -DSOURCE_DIR=.. -DVERSION=.. -DIN=version.cc.in -DOUT=version.cc -P mpog_version.cmake:
# writes OUT with the project VERSION and `git describe --always --dirty` of SOURCE_DIR (or "no git
# repository" for a tree without one). Run at every build; OUT changes only when the text does, so
# an unchanged tree recompiles nothing.
set(MPOG_GIT_DESCRIPTION "no git repository")
find_program(MPOG_GIT git)
if(MPOG_GIT AND EXISTS "${SOURCE_DIR}/.git")
  execute_process(COMMAND ${MPOG_GIT} -C "${SOURCE_DIR}" describe --always --dirty
                  OUTPUT_VARIABLE described RESULT_VARIABLE rc ERROR_QUIET
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(rc EQUAL 0 AND described)
    set(MPOG_GIT_DESCRIPTION "${described}")
  endif()
elseif(NOT MPOG_GIT)
  set(MPOG_GIT_DESCRIPTION "git not installed")
endif()
set(MPOG_VERSION "${VERSION}")
configure_file("${IN}" "${OUT}" @ONLY)
