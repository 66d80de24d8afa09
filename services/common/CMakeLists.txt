# services/common: what every service main shares (mpog_service): the common config keys, --help,
# the exit codes and the real-time setup, over runtime/. The DDS edge (topic types from / to the
# nodes' core messages) is idl/convert.h.
mpog_library(mpog_service SOURCES service.cc DEPS mpog_runtime mpog_merge_scenario mpog_cars_setup)
