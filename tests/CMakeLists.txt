include(GoogleTest)

# mpog_test(name SOURCES ... DEPS ...): a GoogleTest executable registered with ctest.
function(mpog_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest_main mpog_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
endfunction()

mpog_test(lane_test SOURCES unit/lane_test.cc DEPS mpog_geometry)
mpog_test(nlopt_ocp_test SOURCES unit/nlopt_ocp_test.cc DEPS mpog_nlopt_ocp mpog_merge)
