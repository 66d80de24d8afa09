# Google Benchmark suite: build/bin/mpog-bench (see README "Benchmarks").
# roofline_bench.cc: the roofline's kernels (BM_Kernel_*, issue 17).
# Their main(): benchmark's flags and the project's --version (bench/bench_main.cc).
mpog_library(mpog_bench_main SOURCES bench_main.cc DEPS mpog_cli benchmark::benchmark)
mpog_executable(mpog-bench SOURCES solver_bench.cc roofline_bench.cc DEPS mpog_planner mpog_nlopt_ocp mpog_bench_main)
# The merge study's speed targets: build/bin/mpog-sim-bench (see bench/sim_bench.cc).
mpog_executable(mpog-sim-bench SOURCES sim_bench.cc DEPS mpog_sim mpog_bench_main)
# Games of N cars: build/bin/mpog-cars-bench (see bench/cars_bench.cc).
mpog_executable(mpog-cars-bench SOURCES cars_bench.cc DEPS mpog_cars_setup mpog_bench_main)
# Old against new (issue 17): build/bin/mpog-solution-dump writes the bench problems' solutions in
# full precision; bench/solution_delta.sh OLD NEW builds the same source against two trees.
# Its options on CLI11 directly (the baseline tree has no cli/): bench/solution_dump.cmake.
include(${CMAKE_CURRENT_SOURCE_DIR}/solution_dump.cmake)
mpog_executable(mpog-solution-dump SOURCES solution_dump.cc DEPS mpog_merge)
mpog_solution_dump_setup(mpog-solution-dump)
