# Browser test of the HTML report (docs/charting.md): the real binary renders
# each fixture, then Playwright drives Debian's headless Chromium over it.
# Screenshots go to <build>/test-artifacts/.
if(NOT FLEETPICK_BUILD_WEB)
  return()
endif()
find_program(FLEETPICK_NODE node REQUIRED)
set(artifacts ${PROJECT_BINARY_DIR}/test-artifacts)
foreach(kind simulate compare)
  add_test(NAME web.report_${kind}
    COMMAND ${CMAKE_COMMAND}
      -DFLEETPICK=$<TARGET_FILE:fleetpick>
      -DNODE=${FLEETPICK_NODE}
      -DDATA=${PROJECT_SOURCE_DIR}/tests/report/fixtures/${kind}.json
      -DOUT=${artifacts}/report-${kind}.html
      -DSCREENSHOT=${artifacts}/report-${kind}.png
      -DTEST_SCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/report_test.mjs
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_report_test.cmake)
  set_tests_properties(web.report_${kind} PROPERTIES
    TIMEOUT 120
    ENVIRONMENT "FLEETPICK_WEB_DIR=${PROJECT_SOURCE_DIR}/web")
endforeach()
