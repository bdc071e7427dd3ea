# A tiny program built against naograsp the way a user builds it (scripts/check-package.sh, ctest test
# `package_consumer`): NAOGRASP_CONSUMER_MODE=find_package uses an installed naograsp (CMAKE_PREFIX_PATH),
# NAOGRASP_CONSUMER_MODE=subdirectory adds the source tree NAOGRASP_SOURCE with add_subdirectory().
# consumer.cpp links two modules; consumer_all.cpp (find_package only) all of them, and plugin.cpp (find_package
# only) links one into a shared library that plugin_host.cpp loads.
# Only the C++ language: the package must not need more of its users.
cmake_minimum_required(VERSION 3.22)
project(naograsp_consumer LANGUAGES CXX)

set(NAOGRASP_CONSUMER_MODE "find_package" CACHE STRING "find_package or subdirectory")
if(NAOGRASP_CONSUMER_MODE STREQUAL "find_package")
  find_package(naograsp 0.1 CONFIG REQUIRED COMPONENTS kinematics perception)
elseif(NAOGRASP_CONSUMER_MODE STREQUAL "subdirectory")
  add_subdirectory("${NAOGRASP_SOURCE}" naograsp EXCLUDE_FROM_ALL)
else()
  message(FATAL_ERROR "NAOGRASP_CONSUMER_MODE: '${NAOGRASP_CONSUMER_MODE}' (find_package or subdirectory)")
endif()

add_executable(naograsp_consumer consumer.cpp)
target_link_libraries(naograsp_consumer PRIVATE naograsp::kinematics naograsp::perception)

# Against the installed package also every module (find_package without components: all of them).
if(NAOGRASP_CONSUMER_MODE STREQUAL "find_package")
  find_package(naograsp 0.1 CONFIG REQUIRED)
  add_executable(naograsp_consumer_all consumer_all.cpp)
  target_link_libraries(naograsp_consumer_all PRIVATE naograsp::workflow)
  # A shared library linking the static module libraries (they must be position-independent code).
  add_library(naograsp_plugin SHARED plugin.cpp)
  target_link_libraries(naograsp_plugin PRIVATE naograsp::kinematics)
  set_target_properties(naograsp_plugin PROPERTIES CXX_VISIBILITY_PRESET hidden)
  add_executable(naograsp_plugin_host plugin_host.cpp)
  target_link_libraries(naograsp_plugin_host PRIVATE naograsp_plugin)
endif()
