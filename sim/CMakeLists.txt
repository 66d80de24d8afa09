# The in-process tools: mpog-toy (and later mpog-sim, mpog-plant).
