mpog_library(mpog_farm_node SOURCES farm_node.cc DEPS mpog_service_messages mpog_planner)
mpog_executable(mpog-ne-farm SOURCES main.cc DEPS mpog_farm_node mpog_dds)
