# The in-process tools: mpog-toy (and later mpog-sim, mpog-plant).
# study latency --runs reads JSON lines (nlohmann/json, header-only).
find_package(nlohmann_json 3 REQUIRED)
mpog_executable(mpog-sim SOURCES sim_main.cc orders_cmd.cc DEPS mpog_sim mpog_cars_setup mpog_cli
  nlohmann_json::nlohmann_json)
mpog_executable(mpog-toy SOURCES toy_main.cc toy_approx_cmd.cc toy_cli.cc DEPS mpog_toy mpog_cli)
mpog_library(mpog_sim SOURCES merge_sim.cc
  DEPS mpog_node_setup mpog_merge_recorder mpog_plant_runner)
# The mock plant: VESC emulators and vehicle dynamics (no I/O), the real-time loop over CAN buses,
# and mpog-plant (which adds DDS); mpog-vesc-drive commands a VESC over any bus (tests, measurements).
mpog_library(mpog_plant SOURCES vesc_emulator.cc plant.cc DEPS mpog_merge mpog_hw_codec mpog_node_types)
mpog_library(mpog_plant_runner SOURCES plant_runner.cc DEPS mpog_plant mpog_can_bus mpog_runtime)
mpog_executable(mpog-plant SOURCES plant_main.cc
  DEPS mpog_plant_runner mpog_merge_scenario mpog_dds mpog_idl_convert mpog_runtime mpog_cli
       spdlog::spdlog)
mpog_executable(mpog-vesc-drive SOURCES vesc_drive_main.cc DEPS mpog_vesc_client mpog_cli)
# The simulator runs the nodes in process: no DDS underneath it either.
mpog_forbid_link_deps(TARGETS mpog_sim FORBIDDEN mpog_idl mpog_dds fastrtps fastcdr)
