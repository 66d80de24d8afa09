mpog_library(mpog_topic_json SOURCES topic_json.cc DEPS mpog_idl)
mpog_executable(mpog-monitor SOURCES main.cc inspect.cc DEPS mpog_merge_recorder mpog_topic_json
  mpog_idl_convert mpog_dds mpog_service)
