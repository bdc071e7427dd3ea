# Run at build time by apps/CMakeLists.txt: writes OUT (naograsp_build_info.hpp) with the checkout's commit,
# `git rev-parse --short HEAD` plus "-dirty" when tracked files differ from it, or "unknown" outside a git
# checkout of SRC (a tarball, even one unpacked inside another repository). The file is rewritten only when
# the text changes, so an unchanged commit recompiles nothing.
set(commit "unknown")
execute_process(COMMAND git -C "${SRC}" rev-parse --show-toplevel OUTPUT_VARIABLE top RESULT_VARIABLE rc
                OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(rc EQUAL 0)
  get_filename_component(top "${top}" REALPATH)
  get_filename_component(src "${SRC}" REALPATH)
endif()
if(rc EQUAL 0 AND top STREQUAL src)
  execute_process(COMMAND git -C "${SRC}" rev-parse --short HEAD OUTPUT_VARIABLE head RESULT_VARIABLE rc
                  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  if(rc EQUAL 0 AND NOT head STREQUAL "")
    set(commit "${head}")
    execute_process(COMMAND git -C "${SRC}" status --porcelain --untracked-files=no OUTPUT_VARIABLE changes
                    RESULT_VARIABLE rc ERROR_QUIET)
    if(rc EQUAL 0 AND NOT changes STREQUAL "")
      string(APPEND commit "-dirty")
    endif()
  endif()
endif()
file(CONFIGURE OUTPUT "${OUT}" CONTENT "// Generated at build time by apps/build_info.cmake; do not edit.
#pragma once
#define NAOGRASP_COMMIT \"${commit}\"
")
