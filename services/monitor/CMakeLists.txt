mpog_library(mpog_topic_json SOURCES topic_json.cc DEPS mpog_idl)
# The MCAP container (record / play's files): zstd for the chunks, zlib's CRC-32.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)
mpog_library(mpog_mcap SOURCES mcap.cc)
target_link_libraries(mpog_mcap PRIVATE PkgConfig::ZSTD ZLIB::ZLIB)
mpog_executable(mpog-monitor SOURCES main.cc args.cc inspect.cc record.cc DEPS mpog_merge_recorder
  mpog_topic_json mpog_idl_convert mpog_dds mpog_service mpog_mcap mpog_cli)
