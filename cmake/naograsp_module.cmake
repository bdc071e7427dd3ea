# naograsp_module(NAME <module> [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Builds src/<module>/*.cpp into the static library naograsp_<module> (alias naograsp::<module>, the name it
# is exported under too), with the public headers in include/naograsp/<module>/. Paths are the naograsp
# project's own (PROJECT_SOURCE_DIR), so the build also works under add_subdirectory() and FetchContent.
# The dependencies are recorded for the package files (cmake/naograsp_package.cmake): a static library's
# private dependencies are link dependencies of whoever links it.
function(naograsp_module)
  cmake_parse_arguments(M "" "NAME" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB _src CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
  add_library(naograsp_${M_NAME} STATIC ${_src})
  add_library(naograsp::${M_NAME} ALIAS naograsp_${M_NAME})
  set_target_properties(naograsp_${M_NAME} PROPERTIES EXPORT_NAME ${M_NAME})
  target_include_directories(naograsp_${M_NAME} PUBLIC "$<BUILD_INTERFACE:${NAOGRASP_SOURCE_DIR}/include>"
                                                        "$<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>"
                                                 PRIVATE "${NAOGRASP_SOURCE_DIR}/src")
  # Header-only private dependencies are needed to compile the module, never to link it: kept out of the
  # exported link interface, so a user need not install them.
  set(_private "")
  foreach(_d IN LISTS M_PRIVATE_DEPS)
    if(_d IN_LIST NAOGRASP_HEADER_ONLY_DEPS)
      list(APPEND _private "$<BUILD_INTERFACE:${_d}>")
    else()
      list(APPEND _private "${_d}")
    endif()
  endforeach()
  target_link_libraries(naograsp_${M_NAME} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${_private})
  target_compile_features(naograsp_${M_NAME} PUBLIC cxx_std_17)
  set_property(GLOBAL APPEND PROPERTY NAOGRASP_MODULE_TARGETS naograsp_${M_NAME})
  set_property(GLOBAL PROPERTY NAOGRASP_MODULE_${M_NAME}_PUBLIC "${M_PUBLIC_DEPS}")
  set_property(GLOBAL PROPERTY NAOGRASP_MODULE_${M_NAME}_PRIVATE "${M_PRIVATE_DEPS}")
endfunction()

# The list of module libraries built so far (for tests, benchmarks and the app).
function(naograsp_all_modules out)
  get_property(_t GLOBAL PROPERTY NAOGRASP_MODULE_TARGETS)
  set(${out} ${_t} PARENT_SCOPE)
endfunction()
