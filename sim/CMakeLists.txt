# The in-process tools: mpog-toy (and later mpog-sim, mpog-plant).
mpog_executable(mpog-sim SOURCES sim_main.cc DEPS mpog_sim)
mpog_executable(mpog-toy SOURCES toy_main.cc DEPS mpog_toy)
mpog_library(mpog_sim SOURCES merge_sim.cc DEPS mpog_planner)
