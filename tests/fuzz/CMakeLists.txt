# libFuzzer targets: tests/fuzz/<name>_fuzz.cpp, each with a seed corpus in tests/fuzz/corpus/<name>/.
# Built only with -DNAOGRASP_BUILD_FUZZ=ON and clang; scripts/fuzz.sh runs them.
naograsp_all_modules(_mods)
file(GLOB _fuzzers CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cpp")
foreach(_f IN LISTS _fuzzers)
  get_filename_component(_n "${_f}" NAME_WE)
  add_executable(${_n} ${_f})
  target_include_directories(${_n} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(${_n} PRIVATE ${_mods} yaml-cpp)
  target_link_options(${_n} PRIVATE -fsanitize=fuzzer)
endforeach()
