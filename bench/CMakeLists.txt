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

# The stock PCL tutorial pipeline as a standalone program (PCL only, nothing of naograsp): the yardstick
# for the in-project PCL reference in perception_bench.
add_executable(pcl_tutorial_standalone pcl_tutorial_standalone.cpp)
target_link_libraries(pcl_tutorial_standalone PRIVATE pcl_common pcl_io pcl_filters pcl_segmentation pcl_search
                                                      pcl_kdtree pcl_sample_consensus)

# grasp_scenes_bench's oracle (its own FCL use against the true solids, OMPL through the peers runner).
if(TARGET grasp_scenes_bench)
  target_sources(grasp_scenes_bench PRIVATE grasp_oracle.cpp)
  target_link_libraries(grasp_scenes_bench PRIVATE fcl)
endif()
