# Fuzz targets: one small file per untrusted input kind (fuzz_target.h says what each defines),
# each built two ways by mpog_fuzz_target():
#  - always: <name>_smoke, the target linked with the seeded driver (fuzz_driver.cc), a ctest that
#    runs the committed corpus (corpus/<name>/, reproducers of what was found) and RUNS seeded
#    mutations of the target's seeds (in the asan preset too: ASan + UBSan on every input);
#  - MPOG_FUZZ=ON with Clang (CMake preset "fuzz"): <name>, a real libFuzzer binary
#    (-fsanitize=fuzzer,address,undefined). Campaigns and findings: docs/fuzzing.md.
option(MPOG_FUZZ "Build the fuzz targets as libFuzzer binaries (needs Clang)" OFF)
if(MPOG_FUZZ AND NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "MPOG_FUZZ=ON needs Clang (libFuzzer), got ${CMAKE_CXX_COMPILER_ID}; "
                      "use the preset: cmake --preset fuzz")
endif()

# What every target shares: require(), the quiet logger (fuzz_target.h).
mpog_library(mpog_fuzz_target SOURCES fuzz_target.cc DEPS spdlog::spdlog)
# The nodes the targets drive: the tracker over a mem: CAN bus with the oracle on every frame it
# sends (tracker_rig.h), the farm and planner (stack_rig.h), both ends of a car's CAN bus
# (vesc_ends.h).
mpog_library(mpog_fuzz_rigs SOURCES tracker_rig.cc stack_rig.cc vesc_ends.cc
  DEPS mpog_fuzz_target mpog_node_setup mpog_vesc_client mpog_hw_codec mpog_plant)

# mpog_fuzz_target(name RUNS n SOURCES ... DEPS ...)
function(mpog_fuzz_target name)
  cmake_parse_arguments(ARG "" "RUNS" "SOURCES;DEPS" ${ARGN})
  add_executable(${name}_smoke ${ARG_SOURCES} fuzz_driver.cc)
  target_link_libraries(${name}_smoke PRIVATE ${ARG_DEPS} mpog_fuzz_target mpog_warnings)
  set_target_properties(${name}_smoke PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  set(corpus)
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
    set(corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  endif()
  add_test(NAME ${name}_smoke COMMAND ${name}_smoke --runs ${ARG_RUNS} --seed 1 ${corpus})
  set_tests_properties(${name}_smoke PROPERTIES TIMEOUT 300 LABELS fuzz)
  if(MPOG_FUZZ)
    add_executable(${name} ${ARG_SOURCES})
    target_link_libraries(${name} PRIVATE ${ARG_DEPS} mpog_fuzz_target mpog_warnings)
    target_compile_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${name} PRIVATE -fsanitize=fuzzer,address,undefined)
    set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  endif()
endfunction()

# The VESC codec and the cannelloni parser as pure functions (round trips, re-encoding).
mpog_fuzz_target(vesc_fuzz RUNS 200000 SOURCES vesc_fuzz.cc DEPS mpog_hw_codec)
# Each topic's CDR payload, deserialised as the DDS layer's reader does (cdr_take.h), through
# idl/convert.h into the nodes that take it.
mpog_fuzz_target(topic_vehicle_state_fuzz RUNS 2000 SOURCES topic_vehicle_state_fuzz.cc
  DEPS mpog_fuzz_rigs mpog_idl_convert)
mpog_fuzz_target(topic_ego_plan_fuzz RUNS 3000 SOURCES topic_ego_plan_fuzz.cc
  DEPS mpog_fuzz_rigs mpog_idl_convert)
mpog_fuzz_target(topic_tracker_status_fuzz RUNS 1500 SOURCES topic_tracker_status_fuzz.cc
  DEPS mpog_fuzz_rigs mpog_idl_convert)
mpog_fuzz_target(topic_game_modes_fuzz RUNS 2000 SOURCES topic_game_modes_fuzz.cc
  DEPS mpog_fuzz_rigs mpog_idl_convert)
mpog_fuzz_target(topic_belief_fuzz RUNS 5000 SOURCES topic_belief_fuzz.cc
  DEPS mpog_idl_convert mpog_merge_recorder mpog_merge_scenario)
# CAN frames and cannelloni datagrams into both ends of a car's bus (vesc_ends.h).
mpog_fuzz_target(can_frame_fuzz RUNS 2000 SOURCES can_frame_fuzz.cc DEPS mpog_fuzz_rigs)
mpog_fuzz_target(cannelloni_fuzz RUNS 4000 SOURCES cannelloni_fuzz.cc DEPS mpog_fuzz_rigs)
# Config and scenario files (text), seeded with the shipped ones.
mpog_fuzz_target(config_fuzz RUNS 8000 SOURCES config_fuzz.cc DEPS mpog_runtime)
mpog_fuzz_target(scenario_fuzz RUNS 2000 SOURCES scenario_fuzz.cc
  DEPS mpog_node_setup mpog_cars_setup)
foreach(t config_fuzz config_fuzz_smoke)
  if(TARGET ${t})
    target_compile_definitions(${t} PRIVATE MPOG_FUZZ_CONFIG_DIR="${PROJECT_SOURCE_DIR}/deploy/config")
  endif()
endforeach()
foreach(t scenario_fuzz scenario_fuzz_smoke)
  if(TARGET ${t})
    target_compile_definitions(${t} PRIVATE
      MPOG_FUZZ_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/deploy/scenarios")
  endif()
endforeach()
