# The real-time stack: one folder per executable, each a thin main around a node class that knows
# nothing of DDS (tested without it); common/ holds what they share. docs/stack.md.
add_subdirectory(common)
add_subdirectory(ne_farm)
add_subdirectory(planner)
add_subdirectory(tracker)
add_subdirectory(monitor)
add_subdirectory(plan_replay)
