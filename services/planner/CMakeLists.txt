mpog_executable(mpog-planner SOURCES main.cc DEPS mpog_planner_node mpog_node_setup mpog_idl_convert mpog_dds mpog_service)
