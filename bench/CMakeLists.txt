# Google Benchmark suite: build/bin/mpog-bench (see README "Benchmarks").
mpog_executable(mpog-bench SOURCES solver_bench.cc DEPS mpog_planner mpog_nlopt_ocp benchmark::benchmark)
