# The library as a package others build against (included by the top-level CMakeLists when NAOGRASP_INSTALL):
#  - install rules for every module library (static, exported as naograsp::<module>) and the public headers;
#  - lib/cmake/naograsp/: naograspConfig.cmake (find_package(naograsp CONFIG [COMPONENTS <module>...])),
#    which finds the third-party packages the requested modules need to link, and the version file;
#  - lib/pkgconfig/: naograsp.pc (every module) and naograsp-<module>.pc.
# Both are generated from the dependencies each src/<module>/CMakeLists.txt declares (naograsp_module), so a
# new dependency cannot be forgotten here: an unknown one stops the configure step below.
include(CMakePackageConfigHelpers)

set(_pkg_cmake_dir "${CMAKE_INSTALL_LIBDIR}/cmake/naograsp")
set(_pkg_targets "")
foreach(m IN LISTS NAOGRASP_MODULES)
  list(APPEND _pkg_targets naograsp_${m})
endforeach()

install(TARGETS ${_pkg_targets} EXPORT naograspTargets
        ARCHIVE DESTINATION "${CMAKE_INSTALL_LIBDIR}"
        INCLUDES DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}")
# The public headers of the installed modules (the peers' are not part of the library).
foreach(m IN LISTS NAOGRASP_MODULES)
  install(DIRECTORY "${NAOGRASP_SOURCE_DIR}/include/naograsp/${m}"
          DESTINATION "${CMAKE_INSTALL_INCLUDEDIR}/naograsp" FILES_MATCHING PATTERN "*.hpp")
endforeach()
install(EXPORT naograspTargets NAMESPACE naograsp:: FILE naograspTargets.cmake DESTINATION "${_pkg_cmake_dir}")

# What one dependency named in a module's PUBLIC_DEPS/PRIVATE_DEPS means for the users of the installed
# module: the find_dependency() call of the CMake package (<package>[:<component>]) and the pkg-config
# Requires (public: its compile flags are needed) or Libs (private: linking only; every one of these is a
# shared library, which brings its own dependencies).
function(_naograsp_dep_info dep is_public out_find out_requires out_libs)
  set(_find "")
  set(_req "")
  set(_libs "")
  if(dep MATCHES "^naograsp_(.+)$")
    set(_req "naograsp-${CMAKE_MATCH_1}")
  elseif(dep STREQUAL "Eigen3::Eigen")
    set(_find "Eigen3")
    set(_req "eigen3")
  elseif(dep STREQUAL "yaml-cpp")
    set(_find "yaml-cpp")
    set(_req "yaml-cpp")
  elseif(dep MATCHES "^pcl_(.+)$")
    set(_find "PCL:${CMAKE_MATCH_1}")
    if(is_public)
      set(_req "${dep}")
    else()
      set(_libs "-l${dep}")
    endif()
  elseif(dep MATCHES "^opencv_(.+)$")
    set(_find "OpenCV:${CMAKE_MATCH_1}")
    set(_libs "-l${dep}")
  elseif(dep STREQUAL "octomap")
    set(_find "octomap")
    set(_libs "-loctomap -loctomath")
  elseif(dep STREQUAL "fcl")
    # Not fcl.pc's flags: its Cflags say -std=c++11.
    set(_find "fcl")
    set(_libs "-lfcl")
  elseif(dep STREQUAL "ZLIB::ZLIB")
    set(_find "ZLIB")
    set(_req "zlib")
  elseif(dep STREQUAL "Threads::Threads")
    set(_find "Threads")
    set(_libs "-pthread")
  elseif(dep STREQUAL "Ceres::ceres")
    set(_find "Ceres")
    set(_libs "-lceres")
  elseif(dep IN_LIST NAOGRASP_HEADER_ONLY_DEPS)
    # Compile-time only (and private): nothing for the users.
  else()
    message(FATAL_ERROR "cmake/naograsp_package.cmake: no package rule for the dependency '${dep}'; add one")
  endif()
  set(${out_find} "${_find}" PARENT_SCOPE)
  set(${out_requires} "${_req}" PARENT_SCOPE)
  set(${out_libs} "${_libs}" PARENT_SCOPE)
endfunction()

# The .pc files find the prefix from where they are (${pcfiledir}): relocatable like the CMake package, so
# `cmake --install build --prefix DIR` gives working files in DIR.
if(IS_ABSOLUTE "${CMAKE_INSTALL_LIBDIR}")
  set(PC_PREFIX "${CMAKE_INSTALL_PREFIX}")
else()
  file(RELATIVE_PATH _up "/prefix/${CMAKE_INSTALL_LIBDIR}/pkgconfig" "/prefix")
  string(REGEX REPLACE "/$" "" _up "${_up}")
  set(PC_PREFIX "\${pcfiledir}/${_up}")
endif()

set(NAOGRASP_CONFIG_TABLES "")
set(_pc_all_requires "")
foreach(m IN LISTS NAOGRASP_MODULES)
  get_property(_pub GLOBAL PROPERTY NAOGRASP_MODULE_${m}_PUBLIC)
  get_property(_priv GLOBAL PROPERTY NAOGRASP_MODULE_${m}_PRIVATE)
  set(_mods "")
  set(_finds "")
  set(_reqs "")
  set(_libs "")
  foreach(_kind pub priv)
    foreach(_d IN LISTS _${_kind})
      if(_kind STREQUAL "pub")
        set(_is_public TRUE)
      else()
        set(_is_public FALSE)
      endif()
      _naograsp_dep_info("${_d}" ${_is_public} _f _r _l)
      if(_d MATCHES "^naograsp_(.+)$")
        list(APPEND _mods "${CMAKE_MATCH_1}")
      endif()
      if(_f)
        list(APPEND _finds "${_f}")
      endif()
      if(_r)
        list(APPEND _reqs "${_r}")
      endif()
      if(_l)
        string(APPEND _libs " ${_l}")
      endif()
    endforeach()
  endforeach()
  list(REMOVE_DUPLICATES _finds)
  string(APPEND NAOGRASP_CONFIG_TABLES "set(_naograsp_modules_of_${m} \"${_mods}\")\n"
                                       "set(_naograsp_packages_of_${m} \"${_finds}\")\n")
  list(REMOVE_DUPLICATES _reqs)
  list(JOIN _reqs " " _reqs)
  set(PC_NAME "naograsp-${m}")
  set(PC_DESCRIPTION "naograsp ${m} module (static library naograsp_${m})")
  set(PC_REQUIRES "${_reqs}")
  set(PC_LIBS "-L\${libdir} -lnaograsp_${m}${_libs}")
  configure_file("${NAOGRASP_SOURCE_DIR}/cmake/naograsp.pc.in" "${PROJECT_BINARY_DIR}/pkgconfig/naograsp-${m}.pc" @ONLY)
  install(FILES "${PROJECT_BINARY_DIR}/pkgconfig/naograsp-${m}.pc" DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig")
  list(PREPEND _pc_all_requires "naograsp-${m}")
endforeach()
# naograsp.pc: the whole library (every module; the dependants first, for the static link order).
list(JOIN _pc_all_requires " " PC_REQUIRES)
set(PC_NAME "naograsp")
set(PC_DESCRIPTION "NAO humanoid arm kinematics, Kinect perception, calibration, planning and grasp runs (all modules)")
set(PC_LIBS "")
configure_file("${NAOGRASP_SOURCE_DIR}/cmake/naograsp.pc.in" "${PROJECT_BINARY_DIR}/pkgconfig/naograsp.pc" @ONLY)
install(FILES "${PROJECT_BINARY_DIR}/pkgconfig/naograsp.pc" DESTINATION "${CMAKE_INSTALL_LIBDIR}/pkgconfig")

string(REPLACE ";" " " NAOGRASP_CONFIG_MODULES "${NAOGRASP_MODULES}")
configure_package_config_file("${NAOGRASP_SOURCE_DIR}/cmake/naograspConfig.cmake.in"
                              "${PROJECT_BINARY_DIR}/naograspConfig.cmake" INSTALL_DESTINATION "${_pkg_cmake_dir}")
# 0.x: a minor version may break the interface.
write_basic_package_version_file("${PROJECT_BINARY_DIR}/naograspConfigVersion.cmake"
                                 VERSION "${PROJECT_VERSION}" COMPATIBILITY SameMinorVersion)
install(FILES "${PROJECT_BINARY_DIR}/naograspConfig.cmake" "${PROJECT_BINARY_DIR}/naograspConfigVersion.cmake"
        DESTINATION "${_pkg_cmake_dir}")
