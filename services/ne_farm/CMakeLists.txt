mpog_executable(mpog-ne-farm SOURCES main.cc DEPS mpog_farm_node mpog_node_setup mpog_idl_convert mpog_dds mpog_service)
