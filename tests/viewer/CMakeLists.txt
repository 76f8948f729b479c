# Viewer tests: the `openmocap view` CLI and the headless-Chromium browser
# test (skipped when chromium is not installed or the build has no bundle).
file(GLOB _omc_viewer_tests CONFIGURE_DEPENDS "${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp")
add_executable(test_viewer ${_omc_viewer_tests})
target_include_directories(test_viewer PRIVATE "${CMAKE_CURRENT_SOURCE_DIR}")
target_link_libraries(test_viewer PRIVATE omc_test_support omc_take ZLIB::ZLIB GTest::gtest GTest::gtest_main)
gtest_discover_tests(test_viewer DISCOVERY_TIMEOUT 60 NO_PRETTY_VALUES
  PROPERTIES ENVIRONMENT "OPENMOCAP_SOURCE=${PROJECT_SOURCE_DIR}" TIMEOUT 180)
