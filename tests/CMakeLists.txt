add_library(omc_test_support STATIC support/test_data.cpp)
target_include_directories(omc_test_support PUBLIC "${CMAKE_CURRENT_SOURCE_DIR}/support")
target_link_libraries(omc_test_support PUBLIC omc_core GTest::gtest)
target_compile_definitions(omc_test_support PRIVATE
  OPENMOCAP_DEFAULT_DATA_DIR="${OPENMOCAP_DEFAULT_DATA_DIR}"
  OPENMOCAP_SOURCE_DIR="${OPENMOCAP_SOURCE_DIR}"
  OPENMOCAP_CLI_PATH="$<TARGET_FILE:openmocap>")
add_dependencies(omc_test_support openmocap)

omc_add_module_tests(core DEPS omc_core)
omc_add_module_tests(skeleton DEPS omc_skeleton)
omc_add_module_tests(io DEPS omc_io)
omc_add_module_tests(markers DEPS omc_markers omc_skeleton)
omc_add_module_tests(body DEPS omc_body)
omc_add_module_tests(capture DEPS omc_capture)
omc_add_module_tests(dataset DEPS omc_dataset)
omc_add_module_tests(solver DEPS omc_solver)
if(TARGET omc_train)
  omc_add_module_tests(train DEPS omc_train)
endif()
omc_add_module_tests(baselines DEPS omc_baselines)
omc_add_module_tests(take DEPS omc_take)
omc_add_module_tests(stream DEPS omc_stream)
omc_add_module_tests(cli DEPS omc_body)
