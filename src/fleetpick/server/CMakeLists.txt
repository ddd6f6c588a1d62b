# fleetpick_server: the HTTP/JSON API of `fleetpick serve` (docs/server.md,
# "HTTP API") on cpp-httplib. docs/api/openapi.yaml is embedded as a
# generated .cpp (cmake/embed_text.cmake), regenerated when it changes.
find_package(PkgConfig REQUIRED)
pkg_check_modules(CPPHTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

set(openapi_src ${PROJECT_SOURCE_DIR}/docs/api/openapi.yaml)
set(openapi_cpp ${CMAKE_CURRENT_BINARY_DIR}/openapi_document.cpp)
add_custom_command(
  OUTPUT ${openapi_cpp}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${openapi_src} -DOUTPUT=${openapi_cpp}
          -DHEADER=fleetpick/server/openapi.h -DNAMESPACE=fleetpick::server
          -DFUNCTION=openapi_document -P ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  DEPENDS ${openapi_src} ${PROJECT_SOURCE_DIR}/cmake/embed_text.cmake
  COMMENT "server: embedding docs/api/openapi.yaml"
  VERBATIM)

# The browser screens (docs/ui.md, server/ui_pages.h): with
# FLEETPICK_BUILD_WEB, web/build-ui.mjs bundles web/src/live/ into two
# self-contained pages and web/scripts/embed-ui-cpp.mjs embeds them; npm's
# install is the report module's (target fleetpick_web_deps), so that two
# `npm ci` never run at once.
if(FLEETPICK_BUILD_WEB)
  set(web_dir ${PROJECT_SOURCE_DIR}/web)
  set(ui_out ${CMAKE_CURRENT_BINARY_DIR}/ui)
  file(GLOB ui_sources CONFIGURE_DEPENDS ${web_dir}/src/live/* ${web_dir}/src/map.js
       ${web_dir}/src/charts.js)
  add_custom_command(
    OUTPUT ${ui_out}/dashboard.html ${ui_out}/picker.html
    COMMAND ${FLEETPICK_NODE} ${web_dir}/build-ui.mjs --outdir ${ui_out}
    DEPENDS ${web_dir}/build-ui.mjs ${ui_sources} ${web_dir}/package-lock.json
    WORKING_DIRECTORY ${web_dir}
    COMMENT "web: bundling the dashboard and picker screens"
    VERBATIM)
  add_custom_command(
    OUTPUT ${ui_out}/ui_pages.cpp
    COMMAND ${FLEETPICK_NODE} ${web_dir}/scripts/embed-ui-cpp.mjs ${ui_out}/dashboard.html
            ${ui_out}/picker.html ${ui_out}/ui_pages.cpp
    DEPENDS ${ui_out}/dashboard.html ${ui_out}/picker.html ${web_dir}/scripts/embed-ui-cpp.mjs
    COMMENT "web: embedding the screens"
    VERBATIM)
  add_custom_target(fleetpick_ui_pages DEPENDS ${ui_out}/ui_pages.cpp)
  add_dependencies(fleetpick_ui_pages fleetpick_web_deps)
  set(ui_pages_cpp ${ui_out}/ui_pages.cpp)
else()
  set(ui_pages_cpp ui_pages_fallback.cpp)
endif()

fleetpick_module(NAME server
  SOURCES site_service.cpp event_hub.cpp json_io.cpp problem.cpp auth.cpp log.cpp decisions.cpp
          metrics.cpp http_server.cpp ${openapi_cpp} ${ui_pages_cpp}
  DEPS fleetpick::controller fleetpick::config fleetpick::orders fleetpick::dwell fleetpick::core
       PkgConfig::CPPHTTPLIB nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt OpenSSL::Crypto
       Threads::Threads)
if(FLEETPICK_BUILD_WEB)
  add_dependencies(fleetpick_server fleetpick_ui_pages)
endif()
