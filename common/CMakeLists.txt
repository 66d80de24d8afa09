# The algorithm core: Eigen and NLopt only; no DDS, no sockets, no clocks of its own.
mpog_library(mpog_check SOURCES check.cc)
mpog_library(mpog_geometry SOURCES lane.cc DEPS mpog_check)
mpog_library(mpog_dynamics SOURCES bicycle.cc DEPS mpog_geometry Eigen3::Eigen)
if(MPOG_USE_LIBMVEC)
  target_link_libraries(mpog_dynamics PUBLIC mvec)
  target_compile_definitions(mpog_dynamics PRIVATE MPOG_USE_LIBMVEC)
endif()
# Game types, the potential-game view, iLQR, the MaxEnt LQ feedback game and QMDP (templates).
mpog_library(mpog_game SOURCES solve_status.cc lq_status.cc DEPS mpog_check Eigen3::Eigen)
mpog_library(mpog_thread_pool SOURCES thread_pool.cc DEPS mpog_check Threads::Threads)
mpog_library(mpog_merge SOURCES merge.cc merge_ilqr.cc merge_lq.cc DEPS mpog_game mpog_dynamics mpog_thread_pool)
# Games of N cars (common/car_problem.h): the modes as passing orders (orders.cc) and the problems
# and solvers for 3 and 4 cars (2: mpog_merge's), split in two files that compile in parallel.
mpog_library(mpog_cars SOURCES orders.cc car_problem.cc car_problem4.cc DEPS mpog_merge)
mpog_library(mpog_nlopt_ocp SOURCES nlopt_ocp.cc merge_nlopt.cc DEPS mpog_merge NLopt::nlopt)
# The exact MaxEnt NE by quadrature (1-D policies, their KL; the soft Bellman fixed point on a grid).
mpog_library(mpog_maxent_exact SOURCES density1d.cc soft_bellman.cc DEPS mpog_game)
mpog_library(mpog_toy SOURCES toy_game.cc merge1d.cc DEPS mpog_game mpog_maxent_exact)
# The strategies (common/strategy.h): one file each in strategies/ (every file there is built),
# listed once in strategies/registry.cc.
file(GLOB MPOG_STRATEGY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/strategies/*.cc)
mpog_library(mpog_strategy SOURCES ${MPOG_STRATEGY_SOURCES} DEPS mpog_merge mpog_cars)
mpog_library(mpog_planner SOURCES planner.cc planner_n.cc DEPS mpog_strategy mpog_cars NLopt::nlopt)
# Scenario files (docs/scenarios.md): TOML through toml++ (Debian's libtomlplusplus-dev ships a
# CMake config; its pkg-config file is the fallback).
find_package(tomlplusplus 3 QUIET CONFIG)
if(NOT TARGET tomlplusplus::tomlplusplus)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(tomlplusplus REQUIRED IMPORTED_TARGET tomlplusplus>=3)
  add_library(tomlplusplus::tomlplusplus ALIAS PkgConfig::tomlplusplus)
endif()
mpog_library(mpog_scenario SOURCES scenario.cc DEPS mpog_geometry tomlplusplus::tomlplusplus)
# The scenario as the merge game takes it (common/merge_scenario.h): what every entry point loads.
mpog_library(mpog_merge_scenario SOURCES merge_scenario.cc DEPS mpog_scenario mpog_planner)
target_compile_definitions(mpog_merge_scenario PRIVATE
  MPOG_SOURCE_SCENARIO_DIR="${PROJECT_SOURCE_DIR}/deploy/scenarios")
# A scenario as a game of N cars takes it (common/car_setup.h).
mpog_library(mpog_cars_setup SOURCES car_setup.cc DEPS mpog_merge_scenario mpog_cars)
