include(GoogleTest)

# One replacement of global operator new/delete and malloc/calloc/realloc counting allocations
# (support/alloc_counter.h). OBJECT library: linking it adds the object itself to the executable,
# so the replacements are always in (an archive member would only be pulled in on demand).
add_library(mpog_alloc_counter OBJECT support/alloc_counter.cc)
target_include_directories(mpog_alloc_counter PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(mpog_alloc_counter PRIVATE mpog_warnings)

# One precompiled header for every test (GoogleTest, Eigen and the standard library: what their
# units spend most of their parsing on), compiled once here and reused by each mpog_test target;
# they all compile with the same flags.
add_library(mpog_test_pch OBJECT support/pch.cc)
target_link_libraries(mpog_test_pch PRIVATE GTest::gtest Eigen3::Eigen mpog_warnings)
target_precompile_headers(mpog_test_pch PRIVATE
  <gtest/gtest.h> <Eigen/Core> <Eigen/Cholesky> <Eigen/LU>
  <algorithm> <array> <atomic> <chrono> <cmath> <cstdint> <cstdio> <cstring> <functional>
  <limits> <memory> <random> <sstream> <string> <thread> <vector>)

# mpog_test(name SOURCES ... DEPS ... [PREFIX p]): a GoogleTest executable registered with ctest
# (each case as p + Suite.Case, p defaulting to "name.", so `ctest -R name` selects them).
function(mpog_test name)
  cmake_parse_arguments(ARG "" "PREFIX" "SOURCES;DEPS" ${ARGN})
  if(NOT DEFINED ARG_PREFIX)
    set(ARG_PREFIX "${name}.")
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_DEPS} GTest::gtest_main Eigen3::Eigen mpog_warnings)
  target_precompile_headers(${name} REUSE_FROM mpog_test_pch)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  gtest_discover_tests(${name} TEST_PREFIX "${ARG_PREFIX}" DISCOVERY_TIMEOUT 60
                       PROPERTIES TIMEOUT 300)
endfunction()

mpog_test(lane_test SOURCES unit/lane_test.cc DEPS mpog_geometry mpog_alloc_counter)
# Scenario files (common/scenario.h, deploy/scenarios/): merge2 against today's merge, every error.
mpog_test(scenario_test SOURCES unit/scenario_test.cc DEPS mpog_scenario mpog_merge)
target_compile_definitions(scenario_test PRIVATE
  MPOG_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/deploy/scenarios")
mpog_test(nlopt_ocp_test SOURCES unit/nlopt_ocp_test.cc DEPS mpog_nlopt_ocp mpog_merge)
mpog_test(bicycle_test SOURCES unit/bicycle_test.cc DEPS mpog_merge)
mpog_test(toy_test SOURCES unit/toy_test.cc DEPS mpog_toy)
mpog_test(lq_game_test SOURCES unit/lq_game_test.cc DEPS mpog_game)
# The exact MaxEnt NE by quadrature and the approximation studies (docs/toy.md).
mpog_test(soft_bellman_test SOURCES unit/soft_bellman_test.cc DEPS mpog_toy mpog_maxent_exact)
mpog_test(car_game_test SOURCES unit/car_game_test.cc DEPS mpog_merge)
mpog_test(ilqr_test SOURCES unit/ilqr_test.cc DEPS mpog_merge)
# bench/flops.h (the roofline's flop counts, header-only) against a hand count.
mpog_test(flops_test SOURCES unit/flops_test.cc DEPS mpog_game mpog_dynamics)
mpog_test(orders_test SOURCES unit/orders_test.cc DEPS mpog_cars)
mpog_test(cars_test SOURCES unit/cars_test.cc DEPS mpog_cars_setup mpog_planner mpog_alloc_counter)
mpog_test(merge_modes_test SOURCES unit/merge_modes_test.cc DEPS mpog_merge mpog_alloc_counter)
# mpog-toy end to end: the JSON has the MPOGames block; a bad beta is a usage error.
add_test(NAME toy_cli_json COMMAND $<TARGET_FILE:mpog-toy> --json)
set_tests_properties(toy_cli_json PROPERTIES PASS_REGULAR_EXPRESSION "\"mpogames\":\\{\"b0\":\\[")
add_test(NAME toy_cli_bad_beta COMMAND $<TARGET_FILE:mpog-toy> --beta -1)
set_tests_properties(toy_cli_bad_beta PROPERTIES WILL_FAIL TRUE)
add_test(NAME toy_cli_bad_beta_message COMMAND $<TARGET_FILE:mpog-toy> --beta -1)
set_tests_properties(toy_cli_bad_beta_message PROPERTIES
  PASS_REGULAR_EXPRESSION "--beta must be a finite number > 0, got '-1'")
# mpog-toy approx / merge1d (docs/toy.md, "How good the approximations are"): one small row each
# end to end (JSON), and their usage errors (exit code 2, naming the value).
add_test(NAME toy_cli_approx_json
         COMMAND $<TARGET_FILE:mpog-toy> approx --eps-values 0.1 --beta-values 1 --json)
set_tests_properties(toy_cli_approx_json PROPERTIES
  PASS_REGULAR_EXPRESSION "\"rows\":\\[\\{\"eps\":0.1,\"beta\":1,\"ok\":true")
add_test(NAME toy_cli_merge1d_json COMMAND $<TARGET_FILE:mpog-toy> merge1d --beta-values 3
         --leads 0 --points 15 --json)
set_tests_properties(toy_cli_merge1d_json PROPERTIES
  PASS_REGULAR_EXPRESSION "\"exact_unique\":false,\"exact\":\\{\"hedged\":\\{\"converged\":true")
function(mpog_toy_usage_test name pattern)
  add_test(NAME ${name} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2 "${pattern}"
                                $<TARGET_FILE:mpog-toy> ${ARGN})
endfunction()
mpog_toy_usage_test(toy_cli_approx_bad_beta "--beta-values: beta must be > 0, got 0"
                    approx --beta-values 1,0)
mpog_toy_usage_test(toy_cli_approx_bad_item "--eps-values: 'x' is not a finite number"
                    approx --eps-values 0.1,x)
mpog_toy_usage_test(toy_cli_merge1d_bad_beta "--beta-values: beta must be > 0, got -0.5"
                    merge1d --beta-values -0.5)
mpog_toy_usage_test(toy_cli_merge1d_bad_points "--points must be an integer >= 2, got '1'"
                    merge1d --points 1)
mpog_toy_usage_test(toy_cli_merge1d_bad_horizon "--horizon must be 1, 2 or 3, got '7'"
                    merge1d --horizon 7)
# DDS layer (common/dds, idl/): loopback pub/sub, profiles and errors, /dev/shm cleanup, two
# processes, allocation-free steady state.
# common/dds/domain_claim.h: one DDS domain per run on a host.
mpog_test(dds_domain_claim_test SOURCES unit/dds_domain_claim_test.cc DEPS mpog_dds_domain_claim)
mpog_test(dds_pubsub_test SOURCES unit/dds_pubsub_test.cc DEPS mpog_dds mpog_dds_domain_claim mpog_idl)
mpog_test(dds_config_test SOURCES unit/dds_config_test.cc DEPS mpog_dds mpog_dds_domain_claim mpog_idl)
mpog_test(dds_shm_test SOURCES unit/dds_shm_test.cc DEPS mpog_dds mpog_dds_domain_claim mpog_idl)
mpog_test(dds_two_process_test SOURCES unit/dds_two_process_test.cc DEPS mpog_dds mpog_dds_domain_claim mpog_idl)
mpog_test(dds_alloc_test SOURCES unit/dds_alloc_test.cc DEPS mpog_dds mpog_dds_domain_claim mpog_idl mpog_alloc_counter)
# DDS Security: the credentials' checks, the permissions, an unauthenticated participant (each test
# makes its PKI with deploy/security/make-pki.sh).
mpog_test(dds_security_test SOURCES unit/dds_security_test.cc DEPS mpog_dds mpog_dds_domain_claim mpog_dds_security mpog_idl)
target_compile_definitions(dds_security_test PRIVATE
  MPOG_MAKE_PKI="${PROJECT_SOURCE_DIR}/deploy/security/make-pki.sh")
# Real kernel vcan (tests/vcan/README.md). This kernel has no CAN, so vcan tests run inside a qemu
# guest booting Debian's kernel (natively where the host kernel has vcan). vcan_kernel fetches that
# kernel into the build tree once (network to the Debian mirror on first run; no-op when not needed).
# mpog_vcan_test(name VCAN n [TIMEOUT s] COMMAND cmd...): cmd runs with vcan0..vcan(n-1) up, s is
# its own limit (default 60); guests never boot concurrently (RESOURCE_LOCK vcan).
# mpog_vcan_test(name HOST TIMEOUT s COMMAND cmd...): cmd runs on the host and boots the guest
# itself (run-in-guest.sh with --net, MPOG_VCAN_BUILD_DIR set), s being its guest's --timeout.
option(MPOG_VCAN_TESTS "Register the tests that need kernel vcan (a qemu guest on CAN-less kernels)" ON)
if(MPOG_VCAN_TESTS)
  set(MPOG_VCAN_DIR ${CMAKE_CURRENT_SOURCE_DIR}/vcan)
  add_test(NAME vcan_kernel COMMAND ${MPOG_VCAN_DIR}/prepare-kernel.sh --auto ${CMAKE_BINARY_DIR})
  set_tests_properties(vcan_kernel PROPERTIES FIXTURES_SETUP vcan_kernel TIMEOUT 900 LABELS vcan)
  function(mpog_vcan_test name)
    cmake_parse_arguments(ARG "HOST" "VCAN;TIMEOUT" "COMMAND" ${ARGN})
    if(NOT DEFINED ARG_VCAN)
      set(ARG_VCAN 0)
    endif()
    if(NOT ARG_TIMEOUT)
      set(ARG_TIMEOUT 60)
    endif()
    # Worst case: a boot hang (killed at 90 s) and a retry that runs cmd to its limit and needs its
    # own 90 s to boot and power off. ctest's limit sits 30 s beyond that.
    if(ARG_HOST)
      add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E env MPOG_VCAN_BUILD_DIR=${CMAKE_BINARY_DIR}
        ${ARG_COMMAND})
      set_tests_properties(${name} PROPERTIES SKIP_RETURN_CODE 77)
    else()
      add_test(NAME ${name} COMMAND ${MPOG_VCAN_DIR}/run-in-guest.sh --build-dir ${CMAKE_BINARY_DIR}
        --setup-vcan ${ARG_VCAN} --timeout ${ARG_TIMEOUT} --boot-timeout 90 -- ${ARG_COMMAND})
    endif()
    math(EXPR ctest_timeout "${ARG_TIMEOUT} + 2 * 90 + 30")
    # A TCG guest takes a whole core: never beside the stack's real-time tests (mpog_stack),
    # whose merges it starved once (stack_planner_kill grazed at 0.56 m with a guest running).
    set_tests_properties(${name} PROPERTIES FIXTURES_REQUIRED vcan_kernel
      RESOURCE_LOCK "vcan;mpog_stack"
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
# The cansend / candump -L text (hw/can_log.h), and mpog-can dump --log / play over udp buses
# (can-utils' log2long reads the log; a malformed line names FILE:LINE).
mpog_test(hw_can_log_test SOURCES unit/hw_can_log_test.cc DEPS mpog_hw_codec)
add_test(NAME hw_can_log_play COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/can_log_play.sh
  ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(hw_can_log_play PROPERTIES TIMEOUT 120)
add_test(NAME hw_can_cli_bad_frame COMMAND $<TARGET_FILE:mpog-can> send mem:cli "12#ZZ")
set_tests_properties(hw_can_cli_bad_frame PROPERTIES
  PASS_REGULAR_EXPRESSION "malformed frame '12#ZZ'")
add_test(NAME hw_can_cli_unknown_scheme COMMAND $<TARGET_FILE:mpog-can> dump can0)
set_tests_properties(hw_can_cli_unknown_scheme PROPERTIES
  PASS_REGULAR_EXPRESSION "unknown CAN bus URI scheme in 'can0'")
# The decoders under seeded random input (the libFuzzer build is the "fuzz" preset).
add_subdirectory(fuzz)
mpog_test(strategy_test SOURCES unit/strategy_test.cc DEPS mpog_strategy)
mpog_test(planner_test SOURCES unit/planner_test.cc DEPS mpog_planner mpog_alloc_counter)
mpog_test(merge_sim_test SOURCES unit/merge_sim_test.cc DEPS mpog_sim)
# The command-line convention (cli/app.h): the library, and every tool as a process (--version,
# --flag=value, usage errors and overflow, a subcommand's --help, the man pages, the completion).
mpog_test(cli_test SOURCES unit/cli_test.cc DEPS mpog_cli mpog_runtime)
add_test(NAME ops_cli_convention COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ops/cli_convention.sh
  ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR}/man/man1 ${PROJECT_SOURCE_DIR}/deploy/completion/mpog.bash
  ${PROJECT_VERSION})
set_tests_properties(ops_cli_convention PROPERTIES TIMEOUT 120)
# The real-time stack (services/): config, loop statistics, sd_notify, the services' exit codes;
# topic conversions without DDS; the node classes (tracker over mem: CAN, farm + planner in-process).
mpog_test(services_runtime_test SOURCES unit/services_runtime_test.cc DEPS mpog_service
  PREFIX services_runtime_test.)
add_dependencies(services_runtime_test mpog-ne-farm mpog-planner mpog-tracker)
target_compile_definitions(services_runtime_test PRIVATE
  MPOG_NE_FARM="$<TARGET_FILE:mpog-ne-farm>" MPOG_PLANNER="$<TARGET_FILE:mpog-planner>"
  MPOG_TRACKER="$<TARGET_FILE:mpog-tracker>")
# The DDS edge (idl/convert.h): every topic type to and from its core message.
mpog_test(services_messages_test SOURCES unit/services_messages_test.cc
  DEPS mpog_idl_convert mpog_alloc_counter PREFIX services_messages_test.)
# The nodes (nodes/): their messages and checks, the farm, planner and tracker, the merge recorder.
# None of them (nor their tests) links Fast DDS or Fast CDR: the configure step checks it.
mpog_test(nodes_messages_test SOURCES unit/nodes_messages_test.cc
  DEPS mpog_node_types mpog_planner mpog_cars_setup mpog_alloc_counter PREFIX nodes_messages_test.)
mpog_test(nodes_test SOURCES unit/nodes_test.cc
  DEPS mpog_tracker_node mpog_farm_node mpog_planner_node mpog_cars_setup mpog_alloc_counter PREFIX nodes_test.)
mpog_test(nodes_recorder_test SOURCES unit/nodes_recorder_test.cc DEPS mpog_merge_recorder
  PREFIX nodes_recorder_test.)
mpog_forbid_link_deps(TARGETS nodes_messages_test nodes_test nodes_recorder_test
  FORBIDDEN mpog_idl mpog_dds fastrtps fastcdr)
# The mock plant (sim/): VESC emulator and plant dynamics with time passed in.
mpog_test(plant_test SOURCES unit/plant_test.cc DEPS mpog_plant mpog_alloc_counter
  PREFIX plant_test.)
mpog_test(plant_loop_test SOURCES unit/plant_loop_test.cc DEPS mpog_plant_runner mpog_vesc_client
  mpog_alloc_counter PREFIX plant_loop_test.)
# mpog-plant publishing every car's VehicleState to a subscriber in the test (DDS on loopback).
mpog_test(plant_dds_test SOURCES unit/plant_dds_test.cc DEPS mpog_dds mpog_dds_domain_claim mpog_idl PREFIX plant_dds_test.)
target_compile_definitions(plant_dds_test PRIVATE MPOG_PLANT="$<TARGET_FILE:mpog-plant>")
add_dependencies(plant_dds_test mpog-plant)
# mpog-plant and mpog-vesc-drive as processes on the udp bus (tests/integration/plant_udp.sh).
add_test(NAME plant_udp_two_process
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/plant_udp.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(plant_udp_two_process PROPERTIES TIMEOUT 120)
add_dependencies(plant_loop_test mpog-plant mpog-vesc-drive mpog-can)  # built with the tests
# mpog-plant and the client over socketcan:vcan0 in the guest, candump checking the exact frames.
if(MPOG_VCAN_TESTS)
  mpog_vcan_test(plant_vcan VCAN 1 TIMEOUT 180
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan/plant_vcan.sh ${CMAKE_BINARY_DIR}/bin)
  # mpog-tracker driving VESC 23 in mpog-plant over socketcan:vcan0, fed by mpog-plan-replay (a
  # constant-speed plan: the game's solves cannot keep their rates under TCG): the speed follows the
  # plan, candump sees the tracker's frames, the watchdog stops the car when the plans stop.
  # Sanitized services under TCG are far from real time: there the run judges the chain (fresh
  # and stale plan reported, the tracker's frames on the bus, the car ends stopped, clean exits),
  # not how closely the speed holds the plan nor how fast the stop comes (MPOG_STACK_CHECK=health).
  if(MPOG_SANITIZE)
    set(stack_vcan_env env MPOG_STACK_CHECK=health)
  endif()
  mpog_vcan_test(stack_vcan VCAN 1 TIMEOUT 240
    COMMAND ${stack_vcan_env} ${CMAKE_CURRENT_SOURCE_DIR}/vcan/stack_vcan.sh ${CMAKE_BINARY_DIR}/bin)
  # The guest as car 0's host (tests/vcan/stack_guest_host.sh): the plant and car 0's tracker on
  # socketcan:vcan0 in the guest, the farms, planners, car 1's tracker and the monitor on the host,
  # DDS over the guest's virtio network (a tap in a namespace of the test's): one merge2, mpogames
  # against yield, judged from the outcome, the plant's trace and candump. Sanitized, as stack_vcan
  # (MPOG_STACK_CHECK=health): the sanitized tracker under TCG (5-20x on top of TCG's 15-35x) is
  # far from the real time the merge needs (it ticked at 9 Hz, car 0 froze), so there only the
  # chain's health: clean exits, both cars planned and moved, candump and STATUS as in Release.
  # Needs root (ip netns, the tap); skipped without.
  mpog_vcan_test(stack_guest_host HOST TIMEOUT 170
    COMMAND ${stack_vcan_env} ${CMAKE_CURRENT_SOURCE_DIR}/vcan/stack_guest_host.sh
            ${CMAKE_BINARY_DIR}/bin ${CMAKE_BINARY_DIR})
  # The same run stopped by SIGTERM once qemu and the host's services run: exit 143, its
  # namespace (and tap) gone, none of its processes left.
  mpog_vcan_test(stack_guest_host_sigterm HOST TIMEOUT 60
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/vcan/stack_guest_host.sh ${CMAKE_BINARY_DIR}/bin
            ${CMAKE_BINARY_DIR} --sigterm-check)
  # run-in-guest.sh --net: a bad value is a usage error (exit 2) naming it, before any boot.
  foreach(case IN ITEMS
      "kind|udp:ns:tap0:10.0.0.2/24|the kind must be tap"
      "addr|tap:ns:tap0:10.0.0.300/24|the guest address '10.0.0.300/24' is not IPV4/LEN"
      "parts|tap:ns:tap0|the guest address '' is not IPV4/LEN"
      "no_ns|tap:mpog-no-such-ns:tap0:10.0.0.2/24|no network namespace 'mpog-no-such-ns'")
    string(REPLACE "|" ";" parts "${case}")
    list(GET parts 0 cname)
    list(GET parts 1 value)
    list(GET parts 2 message)
    add_test(NAME vcan_net_usage_${cname} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
      "${message}" ${MPOG_VCAN_DIR}/run-in-guest.sh --build-dir ${CMAKE_BINARY_DIR} --net ${value}
      -- true)
    set_tests_properties(vcan_net_usage_${cname} PROPERTIES LABELS vcan)
  endforeach()
endif()
# mpog-plant's bad input: a clear error naming the value, a non-zero exit.
add_test(NAME plant_cli_help COMMAND $<TARGET_FILE:mpog-plant> --help)
set_tests_properties(plant_cli_help PROPERTIES
  PASS_REGULAR_EXPRESSION "udp://239\\.0\\.0\\.1:20000.*socketcan:vcan0")
foreach(case IN ITEMS
    "unknown_scheme|--car;0:can0|unknown CAN bus URI scheme in 'can0'"
    "missing_interface|--no-dds;--car;0:socketcan:mpogmissing0|'mpogmissing0'"
    "bad_option|--rate-hz;fast|--rate-hz: not a finite number: 'fast'"
    "slow_rate|--rate-hz;100|rate_hz must be in \\[200, 20000\\], got 100"
    "bad_timeout_mode|--timeout-mode;stop|--timeout-mode: expected coast or brake, got 'stop'"
    "bad_profile|--profile;1:0,1|profile point '0,1': expected T,SPEED,STEER"
    "bad_car|--car;5:udp://239.0.0.1:20000|there are only 2 cars"
    "bad_vesc_id|--car;0:mem:x;--vesc-id;0:300|--vesc-id: must be in 0..254, got 300")
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts -1 message)
  list(SUBLIST parts 1 -1 args)
  list(REMOVE_AT args -1)
  add_test(NAME plant_cli_${name} COMMAND $<TARGET_FILE:mpog-plant> ${args})
  set_tests_properties(plant_cli_${name} PROPERTIES PASS_REGULAR_EXPRESSION "${message}")
  # The exit code: a second test on the same command line.
  add_test(NAME plant_cli_${name}_exit COMMAND $<TARGET_FILE:mpog-plant> ${args})
  set_tests_properties(plant_cli_${name}_exit PROPERTIES WILL_FAIL TRUE)
endforeach()
# mpog-sim bad input: usage errors (exit code 2) that name the value.
function(mpog_sim_usage_test name pattern)
  add_test(NAME ${name} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2 "${pattern}"
                                $<TARGET_FILE:mpog-sim> ${ARGN})
endfunction()
mpog_sim_usage_test(sim_cli_unknown_strategy "unknown strategy 'bogus'" merge --ego bogus --other ml)
mpog_sim_usage_test(sim_cli_negative_latency "--latency-ms must be >= 0, got -5"
                    merge --ego ml --other ml --latency-ms -5)
mpog_sim_usage_test(sim_cli_zero_trials "--trials must be >= 1, got 0" matrix --trials 0)
mpog_sim_usage_test(sim_cli_zero_jobs "--jobs: must be in 1..64, got 0" matrix --trials 1 --jobs 0)
mpog_sim_usage_test(sim_cli_bad_fault "--fault: expected KIND:CAR:T[:D]"
                    merge --fault explode:0:1)
mpog_sim_usage_test(sim_cli_bad_fault_kind "--kinds: unknown fault kind 'explode'"
                    faults --trials 1 --kinds kill_farm,explode)
mpog_sim_usage_test(sim_cli_unknown_inference "--inference: unknown value 'bayes'"
                    merge --ego ml --other ml --inference bayes)
mpog_sim_usage_test(sim_cli_weight_amplitude "--perturb-weight-amplitude must be in [0, 0.5], got 0.6"
                    merge --perturb ambiguous --perturb-weight-amplitude 0.6)
mpog_sim_usage_test(sim_cli_negative_weight_amplitude
                    "--perturb-weight-amplitude must be in [0, 0.5], got -0.1"
                    merge --perturb ambiguous --perturb-weight-amplitude -0.1)
mpog_sim_usage_test(sim_cli_negative_frequency "--perturb-frequency must be >= 0, got -1"
                    merge --perturb ambiguous --perturb-frequency -1)
mpog_sim_usage_test(sim_cli_ambiguous_single_mode "its strategy yield solves 1"
                    merge --other yield --perturb ambiguous)
mpog_sim_usage_test(sim_cli_study_weight_amplitude
                    "--amplitudes: weight amplitudes must be in [0, 0.5], got 0.7"
                    study ambiguous --amplitudes 0.25,0.7)
# ML under latency (docs/study.md): delays negative or longer than the horizon (T dt = 3 s), and
# the study's seeds.
mpog_sim_usage_test(sim_cli_negative_planner_delay
                    "--planner-delay-ms must be in [0, 3000] ms (0 to the game's horizon), got -5 ms"
                    merge --ego ml --other ml --planner-delay-ms -5)
mpog_sim_usage_test(sim_cli_actuation_delay_beyond_horizon
                    "--actuation-delay-ms must be in [0, 3000] ms (0 to the game's horizon), got 3500 ms"
                    matrix --trials 1 --actuation-delay-ms 3500)
mpog_sim_usage_test(sim_cli_study_latency_beyond_horizon
                    "--latencies must be in [0, 3000] ms (0 to the game's horizon), got 4000 ms"
                    study latency --latencies 0,4000)
mpog_sim_usage_test(sim_cli_study_negative_delay "got -1 ms"
                    study perturb --planner-delay-ms -1)
mpog_sim_usage_test(sim_cli_study_zero_seeds "--seeds must be >= 1, got 0"
                    study latency --seeds 0)
# The study's smoke test: ml-ml at two latencies, one seed (two 10 s merges).
add_test(NAME sim_study_latency_smoke
  COMMAND $<TARGET_FILE:mpog-sim> study latency --seeds 1 --latencies 0,100 --pairs ml-ml --json)
set_tests_properties(sim_study_latency_smoke PROPERTIES PASS_REGULAR_EXPRESSION
  "\"latency_ms\":0,\"pair\":\"ml-ml\",\"success\":1,.*\"latency_ms\":100,\"pair\":\"ml-ml\",\"success\":")
mpog_sim_usage_test(sim_cli_orders_bad_option "mpog-sim orders: The following argument was not expected: --bogus"
                    orders --bogus)
mpog_sim_usage_test(sim_cli_orders_five_cars "5 cars, but this build runs at most 4"
                    orders --scenario ${CMAKE_CURRENT_SOURCE_DIR}/data/five_cars.toml)
# mpog-sim orders on the N-car scenarios: every passing order and how many are valid.
add_test(NAME sim_cli_orders_merge3 COMMAND $<TARGET_FILE:mpog-sim> orders --scenario merge3 --json)
set_tests_properties(sim_cli_orders_merge3 PROPERTIES
  PASS_REGULAR_EXPRESSION "\"cars\":3,.*\"Z\":3,\"valid\":3,.*\"order\":\"merge:0<2<1\"")
add_test(NAME sim_cli_orders_intersection3
         COMMAND $<TARGET_FILE:mpog-sim> orders --scenario intersection3 --json)
set_tests_properties(sim_cli_orders_intersection3 PROPERTIES
  PASS_REGULAR_EXPRESSION "\"Z\":6,\"valid\":6,")
# The whole stack as processes (deploy/launch.sh over udp CAN and loopback DDS): merges, and the
# tracker's watchdog stopping a car whose planner was killed. CPU-heavy: one at a time.
add_test(NAME stack_merge_mpogames_vs_yield COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_merge.sh
  ${CMAKE_BINARY_DIR}/bin mpogames yield)
add_test(NAME stack_merge_mpogames_vs_mpogames
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_merge.sh ${CMAKE_BINARY_DIR}/bin mpogames mpogames)
add_test(NAME stack_planner_kill
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_planner_kill.sh ${CMAKE_BINARY_DIR}/bin)
# The plant dying ends the launcher with exit 1 and a message (docs/operations.md, supervision).
add_test(NAME stack_plant_death
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_plant_death.sh ${CMAKE_BINARY_DIR}/bin)
# kill -9 of a tracker: its VESC's timeout on the bus and the tracker's exit reach the outcome.
add_test(NAME stack_tracker_kill
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_tracker_kill.sh ${CMAKE_BINARY_DIR}/bin)
# A second writer of car 0's plans during a merge: dropped, counted, reported.
add_test(NAME stack_foreign_plan
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_foreign_plan.sh ${CMAKE_BINARY_DIR}/bin)
# DDS Security (deploy/launch.sh --secure): car 1's credentials cannot publish car 0's plans, a
# participant without credentials sees nothing, and the merge is not disturbed. Release only: in
# the sanitized build the 8 participants' handshakes left 1-2 of the plant's 7 readers unmatched
# after 25 s on a busy machine, and the run failed (dds_security_test covers the same refusals
# there, between participants of one process).
if(NOT MPOG_SANITIZE)
  add_test(NAME stack_secure
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_secure.sh ${CMAKE_BINARY_DIR}/bin)
  set_tests_properties(stack_secure PROPERTIES TIMEOUT 120 RESOURCE_LOCK mpog_stack LABELS stack)
endif()
# Tampered, expired or missing credentials: exit 2 at start, naming the file.
add_test(NAME secure_certs
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/secure_certs.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(secure_certs PROPERTIES TIMEOUT 120)
# One scenario file through mpog-sim and deploy/launch.sh: both succeed in the same order.
add_test(NAME stack_sim_vs_stack
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/sim_vs_stack.sh ${CMAKE_BINARY_DIR}/bin merge2)
# The fault campaign's smokes (docs/operations.md, "Faults"): every kind once on each car in the
# simulator (exit 3 on a collision), and one trial of each kind through the stack (Release only:
# a sanitized stack is not real-time, and a collision there would not say much).
add_test(NAME sim_faults_smoke COMMAND $<TARGET_FILE:mpog-sim> faults --trials 1
  --pairs mpogames-yield --duration-s 6)
set_tests_properties(sim_faults_smoke PROPERTIES TIMEOUT 600)  # 174 s sanitized, 2 cores busy
if(NOT MPOG_SANITIZE)
  add_test(NAME stack_faults_smoke
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/faults.sh --bin ${CMAKE_BINARY_DIR}/bin
      --trials 6 --duration-s 6)
  set_tests_properties(stack_faults_smoke PROPERTIES TIMEOUT 300 RESOURCE_LOCK mpog_stack
    LABELS stack)
endif()
# Table I over the stack (deploy/table1.sh; docs/study.md, "Table I over the stack"): one trial
# of four pairs beside mpog-sim matrix, and a crashing launcher reported as a failed trial, not an
# outcome (Release only, as the fault campaign's smoke: a sanitized stack is not real-time). Its
# bad input (exit 2 naming the value) runs in both builds.
if(NOT MPOG_SANITIZE)
  add_test(NAME stack_table1_smoke
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_table1.sh ${CMAKE_BINARY_DIR}/bin)
  add_test(NAME stack_table1_failed_launch
    COMMAND env MPOG_TABLE1_FAKE_PLANNER=1
      ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_table1.sh ${CMAKE_BINARY_DIR}/bin)
  set_tests_properties(stack_table1_smoke stack_table1_failed_launch PROPERTIES TIMEOUT 180
    RESOURCE_LOCK mpog_stack LABELS stack)
endif()
add_test(NAME table1_cli_zero_trials COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--trials '0' is not an integer >= 1" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/table1.sh --trials 0)
add_test(NAME table1_cli_fractional_trials COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--trials '2.5' is not an integer >= 1" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/table1.sh --trials 2.5)
add_test(NAME table1_cli_bad_pair COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--pairs: 'ml-bogus' is not EGO-OTHER" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/table1.sh
  --trials 1 --pairs mpogames-ml,ml-bogus)
# ML under latency over the stack (deploy/latency.sh; docs/study.md, "ML under latency"): its
# tables are mpog-sim study latency's over the runs' outcomes (--runs, checked on a synthetic file
# in both builds); a smoke of two runs through the stack (Release only, as table1's); bad input.
add_test(NAME latency_runs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/latency_runs.sh
  ${CMAKE_BINARY_DIR}/bin)
if(NOT MPOG_SANITIZE)
  add_test(NAME stack_latency_smoke
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_latency.sh ${CMAKE_BINARY_DIR}/bin)
  set_tests_properties(stack_latency_smoke PROPERTIES TIMEOUT 180 RESOURCE_LOCK mpog_stack
    LABELS stack)
endif()
add_test(NAME latency_cli_zero_seeds COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--seeds '0' is not an integer >= 1" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/latency.sh --seeds 0)
add_test(NAME latency_cli_short_duration COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--duration-s '4' is not a number >= 6" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/latency.sh
  --duration-s 4)
add_test(NAME latency_cli_latency_past_horizon COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--latencies" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/latency.sh --bin ${CMAKE_BINARY_DIR}/bin
  --latencies 0,9000)
add_test(NAME latency_cli_bad_pair COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "ml-bogus" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/latency.sh --bin ${CMAKE_BINARY_DIR}/bin
  --pairs ml-bogus)
# deploy/launch.sh --hosts and deploy/dds/hosts_profiles.py: bad input exits 2 naming the value.
add_test(NAME launch_cli_bad_hosts COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--hosts 'lan' is not loopback or netns" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/launch.sh --hosts lan)
add_test(NAME launch_cli_can_with_netns COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--can 'udp://239.0.0.1:20000' with --hosts netns" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/launch.sh
  --hosts netns --can udp://239.0.0.1:20000)
add_test(NAME hosts_profiles_cli_bad_address COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "'10.0.0' (host car0) is not an IPv4 address" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/dds/hosts_profiles.py
  ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/dds/mpog_qos.xml /dev/null plant=10.213.0.1 car0=10.0.0)
add_test(NAME hosts_profiles_cli_loopback_address COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "127.0.0.1 (host plant) is not a host's unicast address"
  ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/dds/hosts_profiles.py
  ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/dds/mpog_qos.xml /dev/null plant=127.0.0.1)
add_test(NAME hosts_profiles_cli_bad_spec COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "'car0:10.213.0.11' is not NAME=IPV4" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/dds/hosts_profiles.py
  ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/dds/mpog_qos.xml /dev/null car0:10.213.0.11)
# A scenario that does not load: every entry point exits 2 naming file, line, key and value.
add_test(NAME scenario_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/scenario_cli.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(scenario_cli PROPERTIES TIMEOUT 120)
# Clean shutdown leaves nothing in /dev/shm: every participant on shared memory, and the default
# loopback profile creating nothing there (only this run's domain and processes are judged).
# deploy/launch.sh --hosts netns: the plant and each car in network namespaces of their own, DDS
# over unicast UDP, CAN over cannelloni unicast links; the namespaces gone after a SIGTERM, after
# a SIGKILL (by the next run) and after the merge (tests/integration/stack_netns.sh; needs root,
# skipped without). Sanitized: every process healthy, not the merge's outcome (as stack_merge).
# Three launcher runs: about 40 s on an idle machine; 180 s were exceeded once with the load
# average above 15 (every ip and python3 start slow), hence the long timeout.
add_test(NAME stack_netns
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_netns.sh ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(stack_netns PROPERTIES TIMEOUT 420 RESOURCE_LOCK mpog_stack LABELS stack
  SKIP_RETURN_CODE 77)
if(MPOG_SANITIZE)
  set_tests_properties(stack_netns PROPERTIES ENVIRONMENT "MPOG_STACK_CHECK=health;MPOG_WATCHDOG_SEC=30")
endif()
# The same merge with DDS Security across the namespaces (launch.sh --hosts netns --secure: the
# per-run unicast host profiles with the credentials on top), a participant without credentials on
# car 0's host seeing nothing; and the fault campaign across hosts (deploy/faults.sh --hosts netns
# --secure): a DDS blackout, a CAN outage and a killed planner, no collision, the cuts dropping
# datagrams (tests/integration/stack_faults_netns.sh). Release only, as stack_secure: the
# sanitized build's handshakes leave readers unmatched past the plant's 25 s on a busy machine.
if(NOT MPOG_SANITIZE)
  add_test(NAME stack_netns_secure
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_netns.sh ${CMAKE_BINARY_DIR}/bin --secure)
  add_test(NAME stack_faults_netns_smoke
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_faults_netns.sh ${CMAKE_BINARY_DIR}/bin)
  set_tests_properties(stack_netns_secure stack_faults_netns_smoke PROPERTIES TIMEOUT 300
    RESOURCE_LOCK mpog_stack LABELS stack SKIP_RETURN_CODE 77)
endif()
# The network faults need the cars on hosts of their own: over loopback, exit 2 naming the kind.
add_test(NAME faults_cli_net_kind_loopback COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "fault kind 'dds_blackout' needs --hosts netns" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/faults.sh
  --trials 1 --kinds kill_farm,dds_blackout)
add_test(NAME launch_cli_net_fault_loopback COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--fault 'can_outage:0:1:0.5': can_outage needs --hosts netns"
  ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/launch.sh --fault can_outage:0:1:0.5)
add_test(NAME launch_cli_net_fault_bad COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "bad --fault 'dds_blackout:0:1'" ${CMAKE_CURRENT_SOURCE_DIR}/../deploy/launch.sh --hosts netns
  --fault dds_blackout:0:1)
foreach(profile IN ITEMS shm_loopback loopback)
  add_test(NAME stack_shm_clean_${profile}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_shm.sh ${CMAKE_BINARY_DIR}/bin ${profile})
endforeach()
set_tests_properties(stack_merge_mpogames_vs_yield stack_merge_mpogames_vs_mpogames stack_planner_kill
  stack_plant_death stack_tracker_kill stack_foreign_plan stack_sim_vs_stack
  stack_shm_clean_shm_loopback stack_shm_clean_loopback
  PROPERTIES TIMEOUT 120 RESOURCE_LOCK mpog_stack LABELS stack)
if(MPOG_SANITIZE)
  # Sanitized services are not real-time: the merge's outcome (and car 0 avoiding the stopped car
  # in the kill test) is judged in the Release run only (tests/integration/stack_*.sh).
  set_tests_properties(stack_merge_mpogames_vs_yield stack_merge_mpogames_vs_mpogames
    stack_planner_kill stack_sim_vs_stack PROPERTIES ENVIRONMENT "MPOG_STACK_CHECK=health;MPOG_WATCHDOG_SEC=30")
  # A sanitized NE farm's solves take seconds (5 s seen with the other core busy), and a service
  # sends WATCHDOG=1 between loop ticks at most every half interval: launch.sh's sd_notify
  # watchdog (2 s, as the units) would restart it. 30 s there; Release keeps the units' 2 s.
  set_tests_properties(stack_plant_death stack_shm_clean_shm_loopback stack_shm_clean_loopback
    PROPERTIES ENVIRONMENT MPOG_WATCHDOG_SEC=30)
  set_tests_properties(stack_tracker_kill stack_foreign_plan
    PROPERTIES ENVIRONMENT "MPOG_STACK_CHECK=health;MPOG_WATCHDOG_SEC=30")
endif()
# Three cars on the merge road through the stack (merge3: cars 0 and 2 on the left lane, car 1 on
# the right, all mpogames): every car's farm, planner and tracker ran, no collision, num_cars 3.
add_test(NAME stack_merge3_smoke
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/stack_merge_cars.sh ${CMAKE_BINARY_DIR}/bin merge3 3 6)
set_tests_properties(stack_merge3_smoke PROPERTIES TIMEOUT 120 RESOURCE_LOCK mpog_stack LABELS stack)
if(MPOG_SANITIZE)
  set_tests_properties(stack_merge3_smoke
    PROPERTIES ENVIRONMENT "MPOG_STACK_CHECK=health;MPOG_WATCHDOG_SEC=30")
endif()
# mpog-tracker as a process over DDS and the udp bus: tracking, bad samples never reaching the
# motor, the watchdog, SIGTERM.
mpog_test(services_tracker_process_test SOURCES unit/services_tracker_process_test.cc
  DEPS mpog_dds mpog_dds_domain_claim mpog_idl mpog_can_bus mpog_runtime PREFIX services_tracker_process_test.)
add_dependencies(services_tracker_process_test mpog-tracker)
target_compile_definitions(services_tracker_process_test PRIVATE
  MPOG_TRACKER="$<TARGET_FILE:mpog-tracker>")
# mpog-plan-replay's bad input: exit code 2 and a line naming the key and value.
add_test(NAME services_plan_replay_bad_speed
  COMMAND sh -c "$<TARGET_FILE:mpog-plan-replay> --speed_mps 9 2>&1; echo \"rc=$?\"")
set_tests_properties(services_plan_replay_bad_speed PROPERTIES
  PASS_REGULAR_EXPRESSION "config key 'speed_mps' = '9' \\(flag --speed_mps\\): out of range.*rc=2")
# deploy/launch.sh's delays: a number >= 0, else exit 2 naming it (before any process starts).
add_test(NAME stack_launch_bad_delay COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_expect.sh 2
  "--actuation-delay-ms 'x5' is not a number >= 0"
  ${CMAKE_SOURCE_DIR}/deploy/launch.sh --actuation-delay-ms x5)
# The services' delays (plan_delay_ms, command_delay_ms): 0 to the scenario's horizon (3000 ms).
add_test(NAME services_planner_bad_plan_delay
  COMMAND sh -c "$<TARGET_FILE:mpog-planner> --plan_delay_ms 4000 2>&1; echo \"rc=$?\"")
set_tests_properties(services_planner_bad_plan_delay PROPERTIES PASS_REGULAR_EXPRESSION
  "config key 'plan_delay_ms' = '4000' \\(flag --plan_delay_ms\\): out of range \\[0, 3000\\].*rc=2")
add_test(NAME services_tracker_bad_command_delay
  COMMAND sh -c "$<TARGET_FILE:mpog-tracker> --command_delay_ms -1 2>&1; echo \"rc=$?\"")
set_tests_properties(services_tracker_bad_command_delay PROPERTIES PASS_REGULAR_EXPRESSION
  "config key 'command_delay_ms' = '-1' \\(flag --command_delay_ms\\): out of range \\[0, 3000\\].*rc=2")
# Operations (docs/operations.md). systemd's notify protocol from the real service processes
# (NOTIFY_SOCKET at a test socket, WATCHDOG_USEC): READY=1, WATCHDOG=1 every half interval.
mpog_test(services_notify_test SOURCES unit/services_notify_test.cc DEPS mpog_dds_domain_claim)
target_compile_definitions(services_notify_test PRIVATE MPOG_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
add_dependencies(services_notify_test mpog-tracker mpog-planner mpog-plant mpog-monitor)
# mpog-monitor claim-domain: a DDS domain per run on a host (the tests' and deploy/launch.sh's).
add_test(NAME ops_claim_domain COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ops/claim_domain.sh
  ${CMAKE_BINARY_DIR}/bin)
# Its last step runs a deploy/launch.sh stack: never beside the other stacks nor a TCG guest
# (mpog_stack; in the sanitizer run beside stack_guest_host both starved: a farm's 2 s watchdog
# and the guest's tracker), and a sanitized farm's first solve takes seconds (MPOG_WATCHDOG_SEC).
set_tests_properties(ops_claim_domain PROPERTIES TIMEOUT 120 RESOURCE_LOCK mpog_stack)
if(MPOG_SANITIZE)
  set_tests_properties(ops_claim_domain PROPERTIES ENVIRONMENT MPOG_WATCHDOG_SEC=30)
endif()
# mpog-monitor list/echo/hz/delay against a running mpog-plant, and its bad-input errors.
add_test(NAME ops_monitor_cli COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ops/monitor_cli.sh
  ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(ops_monitor_cli PROPERTIES TIMEOUT 120)
# The MCAP container of mpog-monitor record / play (services/monitor/mcap.h), and record -> play
# -> record through a stack run, checked by the official MCAP reader under node
# (tests/mcap/check.mjs; exit 77, skipped, only when node is not installed).
mpog_test(mcap_test SOURCES unit/mcap_test.cc DEPS mpog_mcap)
# mpog-monitor serve: its Foxglove WebSocket server on loopback (unit), then the whole of it
# through a stack run: Foxglove's client from npm, the page in Debian's headless Chromium, an MCAP
# recording opened in the page (tests/integration/monitor_serve.sh; exit 77, skipped, only when
# node is not installed).
mpog_test(foxglove_server_test SOURCES unit/foxglove_server_test.cc DEPS mpog_foxglove_server)
add_test(NAME ops_monitor_serve COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/monitor_serve.sh
  ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(ops_monitor_serve PROPERTIES TIMEOUT 240 SKIP_RETURN_CODE 77
  RESOURCE_LOCK mpog_stack LABELS stack)
if(MPOG_SANITIZE)
  set_tests_properties(ops_monitor_serve PROPERTIES ENVIRONMENT
    "MPOG_WATCHDOG_SEC=30;MPOG_SERVE_MIN_MOVE_M=0.05")
endif()
add_test(NAME ops_monitor_record_play COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/integration/monitor_record_play.sh
  ${CMAKE_BINARY_DIR}/bin ${PROJECT_SOURCE_DIR})
set_tests_properties(ops_monitor_record_play PROPERTIES TIMEOUT 240 SKIP_RETURN_CODE 77
  RESOURCE_LOCK mpog_stack LABELS stack)
if(MPOG_SANITIZE)
  set_tests_properties(ops_monitor_record_play PROPERTIES ENVIRONMENT MPOG_WATCHDOG_SEC=30)
endif()
# The systemd units installed for a prefix (cmake --install + deploy/install-units.sh) pass
# systemd-analyze verify without a single line of output.
add_test(NAME ops_units_verify COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ops/units_verify.sh
  ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
# cmake --install into a temporary root (DESTDIR, prefix /usr) and a temporary prefix: the layout,
# the units' paths, and the installed mpog-ne-farm started as its unit starts it.
add_test(NAME ops_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ops/install.sh
  ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(ops_install ops_units_verify PROPERTIES TIMEOUT 120)
# The game core and the hardware layer for other projects: cmake --install --component dev into a
# temporary prefix, then tests/export_consumer built against it through find_package(mpog) and
# through pkg-config, and run (cmake/mpog_export.cmake).
add_test(NAME ops_export COMMAND ${CMAKE_COMMAND} -E env CXX=${CMAKE_CXX_COMPILER}
  ${CMAKE_CURRENT_SOURCE_DIR}/ops/export.sh ${CMAKE_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(ops_export PROPERTIES TIMEOUT 300)
# Both install from this build tree (its install_manifest.txt): one at a time.
set_tests_properties(ops_install ops_units_verify PROPERTIES RESOURCE_LOCK mpog_install)
# Log lines for journald: syslog priority prefixes under systemd (JOURNAL_STREAM), unchanged
# otherwise; the STATUS= text of a loop report.
mpog_test(ops_journald_test SOURCES unit/ops_journald_test.cc DEPS mpog_runtime)
# rt_priority as an unprivileged user (EPERM: a warning, normal priority), within RLIMIT_RTPRIO,
# with the units' CAP_SYS_NICE alone, and as root (runtime::set_thread_realtime, forked children).
mpog_test(ops_rt_priority_test SOURCES unit/ops_rt_priority_test.cc DEPS mpog_runtime)
# The same through a real service: mpog-tracker --rt_priority 10 as nobody without capabilities
# (the EPERM warning, runs on) and with CAP_SYS_NICE alone (SCHED_FIFO). Needs root: else skipped.
add_test(NAME ops_rt_priority_service COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/ops/rt_priority_service.sh
  ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(ops_rt_priority_service PROPERTIES TIMEOUT 60 SKIP_RETURN_CODE 77)
mpog_test(dds_discovery_test SOURCES unit/dds_discovery_test.cc DEPS mpog_dds mpog_dds_domain_claim mpog_idl)
mpog_test(ops_monitor_unit_test SOURCES unit/ops_monitor_unit_test.cc
  DEPS mpog_topic_json mpog_runtime)
