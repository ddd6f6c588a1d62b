# fleetpick_report: report data (report.cpp) and the self-contained HTML page
# (html_report.cpp). The page's code comes from web/ (docs/charting.md):
#   FLEETPICK_BUILD_WEB=ON : npm ci (only when the lock file changes), the
#                            esbuild bundle, then a generated .cpp that embeds
#                            the page as a byte array;
#   FLEETPICK_BUILD_WEB=OFF: html_bundle_fallback.cpp, a text-only page.
set(report_sources report.cpp html_report.cpp)

if(FLEETPICK_BUILD_WEB)
  find_program(FLEETPICK_NODE node REQUIRED)
  find_program(FLEETPICK_NPM npm REQUIRED)
  set(web_dir ${PROJECT_SOURCE_DIR}/web)
  set(web_out ${CMAKE_CURRENT_BINARY_DIR}/web)
  file(GLOB web_sources CONFIGURE_DEPENDS ${web_dir}/src/*)
  add_custom_command(
    OUTPUT ${web_out}/npm-ci.stamp
    COMMAND ${CMAKE_COMMAND} -E make_directory ${web_out}
    COMMAND ${FLEETPICK_NODE} ${web_dir}/scripts/ensure-deps.mjs ${web_out}/npm-ci.stamp
    DEPENDS ${web_dir}/package.json ${web_dir}/package-lock.json ${web_dir}/scripts/ensure-deps.mjs
    WORKING_DIRECTORY ${web_dir}
    COMMENT "web: npm ci (package-lock.json changed)"
    VERBATIM)
  # For other modules that bundle from web/ (server's screens).
  add_custom_target(fleetpick_web_deps DEPENDS ${web_out}/npm-ci.stamp)
  add_custom_command(
    OUTPUT ${web_out}/report.html
    COMMAND ${FLEETPICK_NODE} ${web_dir}/build.mjs --outdir ${web_out}
    DEPENDS ${web_out}/npm-ci.stamp ${web_dir}/build.mjs ${web_sources}
    WORKING_DIRECTORY ${web_dir}
    COMMENT "web: bundling the report page"
    VERBATIM)
  add_custom_command(
    OUTPUT ${web_out}/html_bundle.cpp
    COMMAND ${FLEETPICK_NODE} ${web_dir}/scripts/embed-cpp.mjs ${web_out}/report.html ${web_out}/html_bundle.cpp
    DEPENDS ${web_out}/report.html ${web_dir}/scripts/embed-cpp.mjs
    COMMENT "web: embedding the report page"
    VERBATIM)
  list(APPEND report_sources ${web_out}/html_bundle.cpp)
else()
  list(APPEND report_sources html_bundle_fallback.cpp)
endif()

fleetpick_module(NAME report
  SOURCES ${report_sources}
  DEPS fleetpick::sim nlohmann_json::nlohmann_json fmt::fmt)
