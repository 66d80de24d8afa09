# services/common: what every service shares. mpog_service_runtime (config, logging, signals,
# systemd notify, the periodic loop and its statistics) has no DDS and no topic types;
# mpog_service_messages converts between the core's types and the topic types (Fast CDR only, no
# DDS entities) and is tested without a participant.
mpog_library(mpog_service_runtime SOURCES config.cc runtime.cc loop.cc service.cc
  DEPS mpog_check spdlog::spdlog)
mpog_library(mpog_service_messages SOURCES messages.cc
  DEPS mpog_service_runtime mpog_merge mpog_idl)
