# The real-time stack: one folder per executable, each a thin main that wires a node (nodes/: no
# DDS, tested and simulated without it) to its topics through the DDS edge (idl/convert.h);
# common/ holds what the mains share. docs/stack.md.
add_subdirectory(common)
add_subdirectory(ne_farm)
add_subdirectory(planner)
add_subdirectory(tracker)
add_subdirectory(monitor)
add_subdirectory(plan_replay)
