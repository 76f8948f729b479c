# omc_add_module(<name> DEPS <targets...>)
# Builds src/<name>/*.cpp into the static library omc_<name>; the public
# headers live in include/openmocap/<name>/. Sources are globbed so that a new
# file in a module needs no CMake edit.
function(omc_add_module name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB _src CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/src/${name}/*.cpp")
  if(NOT _src)
    # A module that has no sources yet still links (its issue lands later).
    set(_stub "${CMAKE_BINARY_DIR}/omc_${name}_empty.cpp")
    file(WRITE "${_stub}" "// module ${name}: no sources yet\n")
    set(_src "${_stub}")
  endif()
  add_library(omc_${name} STATIC ${_src})
  target_include_directories(omc_${name} PUBLIC "${PROJECT_SOURCE_DIR}/include")
  target_link_libraries(omc_${name} PUBLIC ${ARG_DEPS})
  target_compile_definitions(omc_${name} PRIVATE
    OPENMOCAP_SOURCE_DIR="${OPENMOCAP_SOURCE_DIR}")
endfunction()

# omc_add_module_tests(<name> DEPS <targets...>)
# One GoogleTest executable per module from tests/<name>/*_test.cpp.
function(omc_add_module_tests name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB _src CONFIGURE_DEPENDS "${PROJECT_SOURCE_DIR}/tests/${name}/*_test.cpp")
  if(NOT _src)
    return()
  endif()
  add_executable(test_${name} ${_src})
  target_link_libraries(test_${name} PRIVATE omc_test_support ${ARG_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  gtest_discover_tests(test_${name} DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES
    PROPERTIES ENVIRONMENT "OPENMOCAP_SOURCE=${PROJECT_SOURCE_DIR}")
endfunction()
