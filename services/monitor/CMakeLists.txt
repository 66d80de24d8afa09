mpog_library(mpog_merge_monitor SOURCES merge_monitor.cc DEPS mpog_service_messages)
mpog_executable(mpog-monitor SOURCES main.cc DEPS mpog_merge_monitor mpog_dds)
