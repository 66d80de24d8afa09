include(GoogleTest)

# mpog_test(name SOURCES ... DEPS ...): a GoogleTest executable registered with ctest.
function(mpog_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;DEPS" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest_main mpog_warnings)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

mpog_test(lane_test SOURCES unit/lane_test.cc DEPS mpog_geometry)
mpog_test(nlopt_ocp_test SOURCES unit/nlopt_ocp_test.cc DEPS mpog_nlopt_ocp mpog_merge)
mpog_test(bicycle_test SOURCES unit/bicycle_test.cc DEPS mpog_merge)
mpog_test(toy_test SOURCES unit/toy_test.cc DEPS mpog_toy)
mpog_test(lq_game_test SOURCES unit/lq_game_test.cc DEPS mpog_game)
mpog_test(car_game_test SOURCES unit/car_game_test.cc DEPS mpog_merge)
mpog_test(ilqr_test SOURCES unit/ilqr_test.cc DEPS mpog_merge)
mpog_test(merge_modes_test SOURCES unit/merge_modes_test.cc DEPS mpog_merge)
# mpog-toy end to end: the JSON has the MPOGames block; a bad beta is a usage error.
add_test(NAME toy_cli_json COMMAND $<TARGET_FILE:mpog-toy> --json)
set_tests_properties(toy_cli_json PROPERTIES PASS_REGULAR_EXPRESSION "\"mpogames\":\\{\"b0\":\\[")
add_test(NAME toy_cli_bad_beta COMMAND $<TARGET_FILE:mpog-toy> --beta -1)
set_tests_properties(toy_cli_bad_beta PROPERTIES WILL_FAIL TRUE)
add_test(NAME toy_cli_bad_beta_message COMMAND $<TARGET_FILE:mpog-toy> --beta -1)
set_tests_properties(toy_cli_bad_beta_message PROPERTIES
  PASS_REGULAR_EXPRESSION "--beta must be a finite number > 0, got '-1'")
# DDS layer (common/dds, idl/): loopback pub/sub, profiles and errors, /dev/shm cleanup, two
# processes, allocation-free steady state.
mpog_test(dds_pubsub_test SOURCES unit/dds_pubsub_test.cc DEPS mpog_dds mpog_idl)
mpog_test(dds_config_test SOURCES unit/dds_config_test.cc DEPS mpog_dds mpog_idl)
mpog_test(dds_shm_test SOURCES unit/dds_shm_test.cc DEPS mpog_dds mpog_idl)
mpog_test(dds_two_process_test SOURCES unit/dds_two_process_test.cc DEPS mpog_dds mpog_idl)
mpog_test(dds_alloc_test SOURCES unit/dds_alloc_test.cc DEPS mpog_dds mpog_idl)
# Real kernel vcan (tests/vcan/README.md). This kernel has no CAN, so vcan tests run inside a qemu
# guest booting Debian's kernel (natively where the host kernel has vcan). vcan_kernel fetches that
# kernel into the build tree once (network to the Debian mirror on first run; no-op when not needed).
# mpog_vcan_test(name VCAN n [TIMEOUT s] COMMAND cmd...): cmd runs with vcan0..vcan(n-1) up, s is
# its own limit (default 60); guests never boot concurrently (RESOURCE_LOCK vcan).
option(MPOG_VCAN_TESTS "Register the tests that need kernel vcan (a qemu guest on CAN-less kernels)" ON)
if(MPOG_VCAN_TESTS)
  set(MPOG_VCAN_DIR ${CMAKE_CURRENT_SOURCE_DIR}/vcan)
  add_test(NAME vcan_kernel COMMAND ${MPOG_VCAN_DIR}/prepare-kernel.sh --auto ${CMAKE_BINARY_DIR})
  set_tests_properties(vcan_kernel PROPERTIES FIXTURES_SETUP vcan_kernel TIMEOUT 900 LABELS vcan)
  function(mpog_vcan_test name)
    cmake_parse_arguments(ARG "" "VCAN;TIMEOUT" "COMMAND" ${ARGN})
    if(NOT DEFINED ARG_VCAN)
      set(ARG_VCAN 0)
    endif()
    if(NOT ARG_TIMEOUT)
      set(ARG_TIMEOUT 60)
    endif()
    # Worst case: a boot hang (killed at 90 s) and a retry that runs cmd to its limit and needs its
    # own 90 s to boot and power off. ctest's limit sits 30 s beyond that.
    add_test(NAME ${name} COMMAND ${MPOG_VCAN_DIR}/run-in-guest.sh --build-dir ${CMAKE_BINARY_DIR}
      --setup-vcan ${ARG_VCAN} --timeout ${ARG_TIMEOUT} --boot-timeout 90 -- ${ARG_COMMAND})
    math(EXPR ctest_timeout "${ARG_TIMEOUT} + 2 * 90 + 30")
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED vcan_kernel RESOURCE_LOCK vcan
      TIMEOUT ${ctest_timeout} LABELS vcan)
  endfunction()
  # candump sees exactly the frame cansend put on vcan0 (and not a non-matching one); vcan0 is vcan.
  mpog_vcan_test(vcan_guest_smoke VCAN 1 TIMEOUT 30 COMMAND ${MPOG_VCAN_DIR}/smoke.sh)
endif()
# Hardware layer (hw/): VESC codec, cannelloni format, CAN bus backends, the VESC client, mpog-can.
mpog_test(hw_vesc_test SOURCES unit/hw_vesc_test.cc DEPS mpog_hw_codec)
mpog_test(hw_cannelloni_test SOURCES unit/hw_cannelloni_test.cc DEPS mpog_hw_codec)
mpog_test(hw_can_bus_test SOURCES unit/hw_can_bus_test.cc DEPS mpog_can_bus)
mpog_test(hw_udp_bus_test SOURCES unit/hw_udp_bus_test.cc DEPS mpog_can_bus)
mpog_test(hw_vesc_client_test SOURCES unit/hw_vesc_client_test.cc DEPS mpog_vesc_client)
# SocketCAN on vcan: skipped where the kernel has no CAN; hw_socketcan_vcan runs it in the guest.
mpog_test(hw_socketcan_test SOURCES unit/hw_socketcan_test.cc DEPS mpog_can_bus)
if(MPOG_VCAN_TESTS)
  mpog_vcan_test(hw_socketcan_vcan VCAN 1 TIMEOUT 120
    COMMAND env MPOG_VCAN_REQUIRED=1 $<TARGET_FILE:hw_socketcan_test>)
endif()
mpog_test(hw_can_tool_test SOURCES unit/hw_can_tool_test.cc DEPS mpog_can_bus)
target_compile_definitions(hw_can_tool_test PRIVATE MPOG_CAN_TOOL="$<TARGET_FILE:mpog-can>")
# GCC 12 with -fsanitize=address reports a false -Wmaybe-uninitialized inside libstdc++'s <regex>.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  target_compile_options(hw_can_tool_test PRIVATE -Wno-maybe-uninitialized)
endif()
add_dependencies(hw_can_tool_test mpog-can)
add_test(NAME hw_can_cli_bad_frame COMMAND $<TARGET_FILE:mpog-can> send mem:cli "12#ZZ")
set_tests_properties(hw_can_cli_bad_frame PROPERTIES
  PASS_REGULAR_EXPRESSION "malformed frame '12#ZZ'")
add_test(NAME hw_can_cli_unknown_scheme COMMAND $<TARGET_FILE:mpog-can> dump can0)
set_tests_properties(hw_can_cli_unknown_scheme PROPERTIES
  PASS_REGULAR_EXPRESSION "unknown CAN bus URI scheme in 'can0'")
# The decoders under seeded random input (the libFuzzer build is the "fuzz" preset).
add_subdirectory(fuzz)
mpog_test(planner_test SOURCES unit/planner_test.cc DEPS mpog_planner)
mpog_test(merge_sim_test SOURCES unit/merge_sim_test.cc DEPS mpog_sim)
# The real-time stack (services/): config, loop statistics, sd_notify, the services' exit codes;
# topic conversions without DDS; the node classes (tracker over mem: CAN, farm + planner in-process).
mpog_test(services_runtime_test SOURCES unit/services_runtime_test.cc DEPS mpog_service_runtime)
add_dependencies(services_runtime_test mpog-ne-farm mpog-planner mpog-tracker)
target_compile_definitions(services_runtime_test PRIVATE
  MPOG_NE_FARM="$<TARGET_FILE:mpog-ne-farm>" MPOG_PLANNER="$<TARGET_FILE:mpog-planner>"
  MPOG_TRACKER="$<TARGET_FILE:mpog-tracker>")
mpog_test(services_messages_test SOURCES unit/services_messages_test.cc
  DEPS mpog_service_messages mpog_planner)
mpog_test(services_nodes_test SOURCES unit/services_nodes_test.cc
  DEPS mpog_tracker_node mpog_farm_node mpog_planner_node)
