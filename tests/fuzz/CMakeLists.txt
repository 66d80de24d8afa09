# The decoders of untrusted bytes under fuzzing (tests/fuzz/vesc_fuzz.cc), two ways:
#  - always: vesc_fuzz_smoke, the target linked with a seeded driver (fuzz_driver.cc), a ctest;
#  - MPOG_FUZZ=ON with Clang (CMake preset "fuzz"): vesc_fuzz, a real libFuzzer binary.
option(MPOG_FUZZ "Build vesc_fuzz as a libFuzzer binary (needs Clang)" OFF)

add_executable(vesc_fuzz_smoke vesc_fuzz.cc fuzz_driver.cc)
target_link_libraries(vesc_fuzz_smoke PRIVATE mpog_hw_codec mpog_warnings)
set_target_properties(vesc_fuzz_smoke PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
add_test(NAME vesc_fuzz_smoke COMMAND vesc_fuzz_smoke 200000 1)
set_tests_properties(vesc_fuzz_smoke PROPERTIES TIMEOUT 120)

if(MPOG_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "MPOG_FUZZ=ON needs Clang (libFuzzer), got ${CMAKE_CXX_COMPILER_ID}; "
                        "use the preset: cmake --preset fuzz")
  endif()
  add_executable(vesc_fuzz vesc_fuzz.cc)
  target_link_libraries(vesc_fuzz PRIVATE mpog_hw_codec mpog_warnings)
  target_compile_options(vesc_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(vesc_fuzz PRIVATE -fsanitize=fuzzer,address,undefined)
  set_target_properties(vesc_fuzz PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
endif()
