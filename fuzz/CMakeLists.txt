# libFuzzer targets, one per parser. Configure a separate build with clang:
#   cmake -S . -B build-fuzz -G Ninja -DCMAKE_CXX_COMPILER=clang++-14 -DOPENMOCAP_FUZZ=ON
# (scripts/run-fuzz.sh does this and runs each target for a bounded time).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "OPENMOCAP_FUZZ needs clang (libFuzzer): -DCMAKE_CXX_COMPILER=clang++-14")
endif()
file(GLOB _fuzz CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/fuzz_*.cpp")
foreach(src ${_fuzz})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE omc_stream omc_body omc_io omc_markers omc_skeleton omc_core)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
# `fuzzers` builds only the fuzz targets (not the CLI or the libraries' users).
string(REGEX REPLACE "[^;]*/(fuzz_[^;/]*)\\.cpp" "\\1" _names "${_fuzz}")
add_custom_target(fuzzers DEPENDS ${_names})
