# runtime/: what every long-running process shares, the services and the mock plant alike: the
# key=value config with its flags, logging, SIGINT/SIGTERM, systemd's notify protocol, the periodic
# loop and its statistics, the rate limiter for logs on the real-time path. No DDS, no topic types.
mpog_library(mpog_runtime SOURCES config.cc runtime.cc loop.cc log_format.cc
  DEPS mpog_check mpog_cli spdlog::spdlog)
