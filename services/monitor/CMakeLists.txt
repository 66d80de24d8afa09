mpog_library(mpog_topic_json SOURCES topic_json.cc DEPS mpog_idl)
# The MCAP container (record / play's files): zstd for the chunks, zlib's CRC-32.
find_package(PkgConfig REQUIRED)
pkg_check_modules(ZSTD REQUIRED IMPORTED_TARGET libzstd)
find_package(ZLIB REQUIRED)
mpog_library(mpog_mcap SOURCES mcap.cc)
target_link_libraries(mpog_mcap PRIVATE PkgConfig::ZSTD ZLIB::ZLIB)
# The stack's topics as record, play and serve see them (names, profiles, IDL schemas).
mpog_library(mpog_stack_topics SOURCES stack_topics.cc DEPS mpog_idl mpog_dds)
# The Foxglove WebSocket server (serve): libwebsockets for HTTP and WebSocket, nlohmann/json.
pkg_check_modules(LWS REQUIRED IMPORTED_TARGET libwebsockets)
find_package(nlohmann_json 3 REQUIRED)
mpog_library(mpog_foxglove_server SOURCES foxglove_server.cc)
target_link_libraries(mpog_foxglove_server PRIVATE PkgConfig::LWS nlohmann_json::nlohmann_json
  spdlog::spdlog)
target_link_libraries(mpog_foxglove_server INTERFACE nlohmann_json::nlohmann_json)
mpog_executable(mpog-monitor SOURCES main.cc args.cc inspect.cc record.cc serve.cc claim.cc DEPS
  mpog_merge_recorder mpog_topic_json mpog_idl_convert mpog_dds mpog_service mpog_mcap
  mpog_stack_topics mpog_foxglove_server mpog_cli mpog_dds_domain_claim)

# The page of serve (services/monitor/web): bundled by esbuild from its npm packages into
# <build>/share/mpog/web (where mpog-monitor in <build>/bin finds it; installed to
# <datadir>/mpog/web). The packages come from deploy/install-deps.sh (npm ci); without them the
# build says so and serve refuses to start without its page.
set(MPOG_WEB_SRC ${CMAKE_CURRENT_SOURCE_DIR}/web)
set(MPOG_WEB_OUT ${CMAKE_BINARY_DIR}/share/mpog/web)
if(EXISTS ${MPOG_WEB_SRC}/node_modules/.bin/esbuild)
  file(GLOB MPOG_WEB_SOURCES CONFIGURE_DEPENDS ${MPOG_WEB_SRC}/src/*.js)
  add_custom_command(
    OUTPUT ${MPOG_WEB_OUT}/app.js ${MPOG_WEB_OUT}/index.html
    COMMAND ${CMAKE_COMMAND} -E make_directory ${MPOG_WEB_OUT}
    COMMAND ${MPOG_WEB_SRC}/node_modules/.bin/esbuild ${MPOG_WEB_SRC}/src/main.js --bundle
      --format=esm --target=es2020 --minify --log-level=warning --outfile=${MPOG_WEB_OUT}/app.js
    COMMAND ${CMAKE_COMMAND} -E copy ${MPOG_WEB_SRC}/index.html ${MPOG_WEB_OUT}/index.html
    DEPENDS ${MPOG_WEB_SOURCES} ${MPOG_WEB_SRC}/index.html ${MPOG_WEB_SRC}/package-lock.json
    COMMENT "Bundling mpog-monitor serve's page (esbuild)")
  add_custom_target(mpog_monitor_web ALL DEPENDS ${MPOG_WEB_OUT}/app.js ${MPOG_WEB_OUT}/index.html)
  install(DIRECTORY ${MPOG_WEB_OUT}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/mpog/web)
else()
  message(WARNING "mpog: ${MPOG_WEB_SRC}/node_modules is missing (run deploy/install-deps.sh): "
                  "mpog-monitor serve's page is not built")
endif()
