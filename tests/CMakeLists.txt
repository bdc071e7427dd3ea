# One GoogleTest program per tests/<name>_test.cpp, linked with every module library.
find_package(GTest REQUIRED)
include(GoogleTest)
naograsp_all_modules(_mods)
file(GLOB _tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
foreach(_t IN LISTS _tests)
  get_filename_component(_n "${_t}" NAME_WE)
  add_executable(${_n} ${_t} test_support.cpp)
  target_include_directories(${_n} PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
  target_link_libraries(${_n} PRIVATE ${_mods} GTest::gtest GTest::gtest_main naograsp_peer_deps yaml-cpp
                                      nlohmann_json::nlohmann_json)
  target_compile_definitions(${_n} PRIVATE NAOGRASP_SHARED_DIR="${NAOGRASP_SHARED_DIR}"
                                           NAOGRASP_SOURCE_DIR="${NAOGRASP_SOURCE_DIR}"
                                           NAOGRASP_BINARY_DIR="${PROJECT_BINARY_DIR}")
  if(TARGET naograsp)
    add_dependencies(${_n} naograsp)
    target_compile_definitions(${_n} PRIVATE NAOGRASP_APP="$<TARGET_FILE:naograsp>")
  endif()
  gtest_discover_tests(${_n} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endforeach()
# crash_safety_test decodes the PNG outputs with OpenCV to check they are complete; perception_cli_test reads
# the pictures' pixels; perception_test decodes our PNG encoder's files.
foreach(_n crash_safety_test perception_cli_test perception_test)
  if(TARGET ${_n})
    target_link_libraries(${_n} PRIVATE opencv_imgcodecs opencv_imgproc opencv_core)
  endif()
endforeach()
# The layering rules of DEVELOPERS.md over the #include lines (which module may include which).
add_test(NAME layering COMMAND bash "${NAOGRASP_SOURCE_DIR}/scripts/check-layering.sh" "${NAOGRASP_SOURCE_DIR}")
# The library as users get it: installs this build into a temporary prefix and builds a small program against
# it with find_package and pkg-config, and against the source tree with add_subdirectory. Not under the
# sanitizers or fuzzing (their runtime flags are the build's, not the package's).
if(NAOGRASP_INSTALL AND NOT NAOGRASP_SANITIZE AND NOT NAOGRASP_BUILD_FUZZ)
  add_test(NAME package_consumer
           COMMAND bash "${NAOGRASP_SOURCE_DIR}/scripts/check-package.sh" "${PROJECT_BINARY_DIR}" "${CMAKE_CXX_COMPILER}")
  # The longest test (it compiles three small programs and, for add_subdirectory, three modules): a high cost
  # makes ctest start it first, beside the others, rather than alone at the end.
  set_tests_properties(package_consumer PROPERTIES TIMEOUT 900 COST 1000)
endif()
