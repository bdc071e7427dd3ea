# naograsp_module(NAME <module> [PUBLIC_DEPS ...] [PRIVATE_DEPS ...])
# Builds src/<module>/*.cpp into the static library naograsp_<module> (alias naograsp::<module>), with the
# public headers in include/naograsp/<module>/.
function(naograsp_module)
  cmake_parse_arguments(M "" "NAME" "PUBLIC_DEPS;PRIVATE_DEPS" ${ARGN})
  file(GLOB _src CONFIGURE_DEPENDS "${CMAKE_SOURCE_DIR}/src/${M_NAME}/*.cpp")
  add_library(naograsp_${M_NAME} STATIC ${_src})
  add_library(naograsp::${M_NAME} ALIAS naograsp_${M_NAME})
  target_include_directories(naograsp_${M_NAME} PUBLIC "${CMAKE_SOURCE_DIR}/include"
                                                 PRIVATE "${CMAKE_SOURCE_DIR}/src")
  target_link_libraries(naograsp_${M_NAME} PUBLIC ${M_PUBLIC_DEPS} PRIVATE ${M_PRIVATE_DEPS})
  set_property(GLOBAL APPEND PROPERTY NAOGRASP_MODULE_TARGETS naograsp_${M_NAME})
endfunction()

# The list of module libraries built so far (for tests, benchmarks and the app).
function(naograsp_all_modules out)
  get_property(_t GLOBAL PROPERTY NAOGRASP_MODULE_TARGETS)
  set(${out} ${_t} PARENT_SCOPE)
endfunction()
