file(GLOB _cmd CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*.cpp")
add_executable(openmocap ${_cmd})
target_link_libraries(openmocap PRIVATE omc_take omc_stream omc_baselines omc_solver omc_dataset omc_capture omc_body omc_io omc_markers omc_skeleton omc_core CLI11::CLI11)
target_compile_definitions(openmocap PRIVATE OPENMOCAP_SOURCE_DIR="${OPENMOCAP_SOURCE_DIR}"
  OPENMOCAP_VERSION="${PROJECT_VERSION}")
# train / eval need the libtorch module; without it they say so at run time.
if(TARGET omc_train)
  target_link_libraries(openmocap PRIVATE omc_train omc_compare)
endif()
install(TARGETS openmocap)
