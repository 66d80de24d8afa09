# The in-process tools: mpog-toy (and later mpog-sim, mpog-plant).
mpog_executable(mpog-sim SOURCES sim_main.cc DEPS mpog_merge)
