# Man pages of the installed tools, generated at build time by help2man from each tool's --help and
# --version (the CLI11 definitions, cli/app.h), into <build>/man/man1 and installed under
# share/man/man1; and the bash completion (deploy/completion/mpog.bash, which asks each tool for
# its words) installed under share/bash-completion/completions once per tool name. Without
# help2man (deploy/install-deps.sh installs it) the man pages are skipped with a message.
function(mpog_man_pages)
  cmake_parse_arguments(ARG "" "" "TOOLS" ${ARGN})
  foreach(tool IN LISTS ARG_TOOLS)
    install(FILES ${PROJECT_SOURCE_DIR}/deploy/completion/mpog.bash
            DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions RENAME ${tool})
  endforeach()
  find_program(MPOG_HELP2MAN help2man)
  if(NOT MPOG_HELP2MAN)
    message(STATUS "mpog: help2man not found: no man pages (deploy/install-deps.sh installs it)")
    return()
  endif()
  set(pages "")
  foreach(tool IN LISTS ARG_TOOLS)
    set(page ${CMAKE_BINARY_DIR}/man/man1/${tool}.1)
    # A tool whose commands have options of their own prints them all with --help-all.
    set(help_option --help)
    if(tool STREQUAL "mpog-sim" OR tool STREQUAL "mpog-can")
      set(help_option --help-all)
    endif()
    add_custom_command(OUTPUT ${page}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${CMAKE_BINARY_DIR}/man/man1
      COMMAND ${MPOG_HELP2MAN} --no-info --no-discard-stderr --section=1 --help-option=${help_option}
              "--name=${MPOG_TOOL_SUMMARY_${tool}}" --output=${page} $<TARGET_FILE:${tool}>
      DEPENDS ${tool} VERBATIM COMMENT "help2man ${tool}")
    list(APPEND pages ${page})
  endforeach()
  add_custom_target(mpog_man_pages ALL DEPENDS ${pages})
  install(FILES ${pages} DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
endfunction()
