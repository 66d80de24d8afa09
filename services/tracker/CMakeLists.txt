mpog_executable(mpog-tracker SOURCES main.cc DEPS mpog_node_setup mpog_idl_convert mpog_dds mpog_service)
