mpog_library(mpog_planner_node SOURCES planner_node.cc DEPS mpog_service_messages mpog_planner)
mpog_executable(mpog-planner SOURCES main.cc DEPS mpog_planner_node mpog_dds)
