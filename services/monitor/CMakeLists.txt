mpog_library(mpog_merge_monitor SOURCES merge_monitor.cc DEPS mpog_service_messages)
mpog_library(mpog_topic_json SOURCES topic_json.cc DEPS mpog_idl)
mpog_executable(mpog-monitor SOURCES main.cc inspect.cc DEPS mpog_merge_monitor mpog_topic_json
  mpog_dds)
