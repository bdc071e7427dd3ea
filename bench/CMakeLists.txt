# One Google Benchmark program per bench/<name>_bench.cpp; kept out of CTest (speed is measured, not asserted).
naograsp_all_modules(_mods)
file(GLOB _benches CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp")
foreach(_b IN LISTS _benches)
  get_filename_component(_n "${_b}" NAME_WE)
  add_executable(${_n} ${_b})
  target_link_libraries(${_n} PRIVATE ${_mods} benchmark::benchmark naograsp_peer_deps)
  target_compile_definitions(${_n} PRIVATE NAOGRASP_SHARED_DIR="${NAOGRASP_SHARED_DIR}"
                                           NAOGRASP_SOURCE_DIR="${NAOGRASP_SOURCE_DIR}")
endforeach()
