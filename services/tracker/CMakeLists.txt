mpog_executable(mpog-tracker SOURCES main.cc DEPS mpog_tracker_node mpog_idl_convert mpog_dds mpog_service)
