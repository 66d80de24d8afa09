mpog_library(mpog_tracker_node SOURCES tracker_node.cc
  DEPS mpog_service_messages mpog_vesc_client)
mpog_executable(mpog-tracker SOURCES main.cc DEPS mpog_tracker_node mpog_dds)
