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

fleetpick_module(NAME server
  SOURCES site_service.cpp event_hub.cpp json_io.cpp problem.cpp auth.cpp log.cpp decisions.cpp
          metrics.cpp http_server.cpp ${openapi_cpp}
  DEPS fleetpick::controller fleetpick::config fleetpick::orders fleetpick::dwell fleetpick::core
       PkgConfig::CPPHTTPLIB nlohmann_json::nlohmann_json spdlog::spdlog fmt::fmt OpenSSL::Crypto
       Threads::Threads)
