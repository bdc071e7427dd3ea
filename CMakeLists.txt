cmake_minimum_required(VERSION 3.22)
# LANGUAGES C CXX: Debian's PCL config otherwise drags VTK's full dependency chain into every link line.
project(naograsp VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
# Under add_subdirectory()/FetchContent the including project owns the build type, and by default only the
# libraries are built (no command, tests, benchmarks or peers) and nothing of ours is installed.
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(NAOGRASP_BUILD_TESTS "Build the GoogleTest suite" ${PROJECT_IS_TOP_LEVEL})
option(NAOGRASP_BUILD_BENCH "Build the Google Benchmark programs in bench/" ${PROJECT_IS_TOP_LEVEL})
option(NAOGRASP_BUILD_APPS "Build the naograsp command" ${PROJECT_IS_TOP_LEVEL})
option(NAOGRASP_WITH_PEERS "Use OMPL / urdfdom / orocos-kdl where installed (peer benchmarks, reference checks)"
       ${PROJECT_IS_TOP_LEVEL})
option(NAOGRASP_INSTALL "Install rules: the module libraries, public headers, CMake package and pkg-config files"
       ${PROJECT_IS_TOP_LEVEL})
option(NAOGRASP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(NAOGRASP_BUILD_FUZZ "Build the libFuzzer targets in tests/fuzz (needs clang)" OFF)

# Never -march=native or AVX: Debian's PCL is built for baseline x86-64 and crashes in Eigen's aligned free
# when our objects are compiled with a different alignment.
add_compile_options(-Wall -Wextra -Wno-unused-parameter)

# Position-independent code, so that the module libraries link into shared libraries and plugins (a Python
# module, a ROS or MoveIt plugin) as well as into programs; a project that includes us may decide otherwise.
# -fno-semantic-interposition keeps GCC's inlining and direct calls inside a library as without -fPIC.
if(NOT DEFINED CMAKE_POSITION_INDEPENDENT_CODE)
  set(CMAKE_POSITION_INDEPENDENT_CODE ON)
endif()
if(CMAKE_POSITION_INDEPENDENT_CODE)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-fno-semantic-interposition NAOGRASP_HAS_NO_SEMANTIC_INTERPOSITION)
  if(NAOGRASP_HAS_NO_SEMANTIC_INTERPOSITION)
    add_compile_options(-fno-semantic-interposition)
  endif()
endif()

find_program(NAOGRASP_LLD ld.lld)
if(NAOGRASP_LLD)
  add_link_options(-fuse-ld=lld)
endif()

if(NAOGRASP_BUILD_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "NAOGRASP_BUILD_FUZZ needs clang: configure with CC=clang CXX=clang++")
  endif()
  # Every library is instrumented for coverage; only the fuzz programs link libFuzzer's main.
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(NAOGRASP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
if(NAOGRASP_SANITIZE OR NAOGRASP_BUILD_FUZZ)
  # Under -fsanitize=address Eigen switches to its own "handmade" aligned allocator, while Debian's
  # prebuilt OMPL and PCL use plain malloc/free. An Eigen template instantiated in both (OMPL's
  # JacobiSVD<MatrixXd>) then binds to our copy for the allocation and to theirs for the free: a
  # bad-free in every OMPL run. Keep the system libraries' allocator ABI; ASan's malloc is 16-aligned.
  add_compile_definitions(EIGEN_MALLOC_ALREADY_ALIGNED=1)
endif()

set(CMAKE_DISABLE_FIND_PACKAGE_VTK ON)
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PCL 1.13 REQUIRED COMPONENTS common io filters sample_consensus segmentation search kdtree)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs)  # imgcodecs: the tests decode our PNGs
# PNG encoding (perception/png.hpp) is ours, on zlib: OpenCV's imgcodecs loads ~140 shared libraries at start.
find_package(ZLIB REQUIRED)
find_package(octomap REQUIRED)
find_package(fcl REQUIRED)
find_package(Ceres REQUIRED)
find_package(Threads REQUIRED)

if(NAOGRASP_WITH_PEERS)
  find_package(ompl QUIET)
  find_package(urdfdom QUIET)
  find_package(orocos_kdl QUIET)
endif()
set(NAOGRASP_HAVE_OMPL OFF)
if(ompl_FOUND OR OMPL_FOUND)
  set(NAOGRASP_HAVE_OMPL ON)
endif()
set(NAOGRASP_HAVE_URDF OFF)
if(urdfdom_FOUND)
  set(NAOGRASP_HAVE_URDF ON)
endif()
set(NAOGRASP_HAVE_KDL OFF)
if(orocos_kdl_FOUND)
  set(NAOGRASP_HAVE_KDL ON)
endif()
message(STATUS "naograsp peers: OMPL=${NAOGRASP_HAVE_OMPL} urdfdom=${NAOGRASP_HAVE_URDF} KDL=${NAOGRASP_HAVE_KDL}")

# naograsp_peer_deps: the optional peer libraries (none have imported targets we can rely on), for the peers
# module (src/peers: the runners of OMPL and stock PCL beside ours), tests and benchmarks; the library itself
# never depends on them. Defines NAOGRASP_HAVE_OMPL/URDF/KDL (0 or 1).
add_library(naograsp_peer_deps INTERFACE)
if(NAOGRASP_HAVE_OMPL)
  target_include_directories(naograsp_peer_deps SYSTEM INTERFACE ${OMPL_INCLUDE_DIRS})
  target_link_libraries(naograsp_peer_deps INTERFACE ${OMPL_LIBRARIES})
endif()
if(NAOGRASP_HAVE_URDF)
  target_link_libraries(naograsp_peer_deps INTERFACE urdfdom::urdfdom_model)
endif()
if(NAOGRASP_HAVE_KDL)
  target_include_directories(naograsp_peer_deps SYSTEM INTERFACE ${orocos_kdl_INCLUDE_DIRS})
  target_link_libraries(naograsp_peer_deps INTERFACE ${orocos_kdl_LIBRARIES})
endif()
foreach(_p OMPL URDF KDL)
  if(NAOGRASP_HAVE_${_p})
    target_compile_definitions(naograsp_peer_deps INTERFACE NAOGRASP_HAVE_${_p}=1)
  else()
    target_compile_definitions(naograsp_peer_deps INTERFACE NAOGRASP_HAVE_${_p}=0)
  endif()
endforeach()

# MuJoCo (Debian's libmujoco-dev, C API; no CMake package in 2.2.2) for the physics rehearsal (src/physics,
# `naograsp rehearse`). Optional: without it the physics module builds and says it is not built. The library's
# installed modules never depend on it. Defines NAOGRASP_HAVE_MUJOCO (0 or 1) through naograsp_mujoco_deps.
option(NAOGRASP_WITH_MUJOCO "Use MuJoCo where installed (physics rehearsal of a grasp run)" ON)
set(NAOGRASP_HAVE_MUJOCO OFF)
if(NAOGRASP_WITH_MUJOCO)
  find_path(NAOGRASP_MUJOCO_INCLUDE_DIR mujoco/mujoco.h)
  find_library(NAOGRASP_MUJOCO_LIBRARY mujoco)
  if(NAOGRASP_MUJOCO_INCLUDE_DIR AND NAOGRASP_MUJOCO_LIBRARY)
    set(NAOGRASP_HAVE_MUJOCO ON)
  endif()
endif()
message(STATUS "naograsp physics: MuJoCo=${NAOGRASP_HAVE_MUJOCO}")
add_library(naograsp_mujoco_deps INTERFACE)
if(NAOGRASP_HAVE_MUJOCO)
  target_include_directories(naograsp_mujoco_deps SYSTEM INTERFACE "${NAOGRASP_MUJOCO_INCLUDE_DIR}")
  target_link_libraries(naograsp_mujoco_deps INTERFACE "${NAOGRASP_MUJOCO_LIBRARY}")
  target_compile_definitions(naograsp_mujoco_deps INTERFACE NAOGRASP_HAVE_MUJOCO=1)
else()
  target_compile_definitions(naograsp_mujoco_deps INTERFACE NAOGRASP_HAVE_MUJOCO=0)
endif()

# Where the shared reference material (../shared next to the checkout) and our own fixtures live.
# PROJECT_SOURCE_DIR, never CMAKE_SOURCE_DIR: under add_subdirectory() the latter is the including project's.
get_filename_component(NAOGRASP_SHARED_DIR "${PROJECT_SOURCE_DIR}/../shared" ABSOLUTE)
set(NAOGRASP_SOURCE_DIR "${PROJECT_SOURCE_DIR}")
# Dependencies needed only to compile a module (header-only): not part of the exported link interface.
set(NAOGRASP_HEADER_ONLY_DEPS nlohmann_json::nlohmann_json)

include(GNUInstallDirs)
include("${PROJECT_SOURCE_DIR}/cmake/naograsp_module.cmake")

# Modules in dependency order; each src/<module>/CMakeLists.txt declares its own dependencies. These are the
# library (installed and exported as naograsp::<module>).
set(NAOGRASP_MODULES core kinematics calibration perception planning mapping grasp workflow)
foreach(m IN LISTS NAOGRASP_MODULES)
  add_subdirectory(src/${m})
endforeach()
# peers: the side-by-side baselines (OMPL's planners, stock PCL) that only apps, tests and benchmarks link;
# never installed.
if(NAOGRASP_BUILD_APPS OR NAOGRASP_BUILD_TESTS OR NAOGRASP_BUILD_BENCH)
  add_subdirectory(src/peers)
  # physics: the MuJoCo rehearsal of a grasp run (optional MuJoCo); like peers, not part of the installed
  # library (its dependency may be absent), linked by the command, tests and benchmarks.
  add_subdirectory(src/physics)
endif()
if(NAOGRASP_INSTALL)
  include("${PROJECT_SOURCE_DIR}/cmake/naograsp_package.cmake")
endif()

if(NAOGRASP_BUILD_APPS)
  add_subdirectory(apps)
endif()

if(NAOGRASP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(NAOGRASP_BUILD_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

if(NAOGRASP_BUILD_BENCH)
  find_package(benchmark REQUIRED)
  add_subdirectory(bench)
endif()
