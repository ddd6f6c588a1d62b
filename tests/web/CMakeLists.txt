# Browser test of the HTML report (docs/charting.md): the real binary renders
# each fixture, then Playwright drives Debian's headless Chromium over it.
# Screenshots go to <build>/test-artifacts/.
if(NOT FLEETPICK_BUILD_WEB)
  return()
endif()
find_program(FLEETPICK_NODE node REQUIRED)
set(artifacts ${PROJECT_BINARY_DIR}/test-artifacts)
foreach(kind simulate compare sweep)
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

# The same checks on reports the simulator writes itself: the default
# scenario's full 8-hour shift (the size and render-time targets of issue 4
# apply to it), a short compare of every policy, and the 5 x 5 sweep of
# max dwell and picker count with 5 replications (issue 10); and 2 hours of
# the default with aisle traffic in one-lane aisles (lane width 3 m), whose
# map has the congestion layer. And a sweep every point of which falls behind
# its demand (1 or 2 robots for the default's 1,500 orders/h): the table
# marks them and the best point is warned about.
set(real_cases
  "simulate_default|simulate -q --report"
  "simulate_traffic|simulate -q --set traffic.model=zones --set traffic.lane_width=3m --set shift=2h --report"
  "compare_default|compare -n 2 --set shift=1h --report"
  "sweep_default|sweep --grid policy.max_dwell=30s,60s,90s,120s,180s --grid pickers.count=10,15,20,25,30 -n 5 --threads 2 --report"
  "sweep_behind|sweep -q --set shift=30min --grid robots.count=1,2 -n 2 --report")
foreach(case ${real_cases})
  string(REPLACE "|" ";" parts "${case}")
  list(GET parts 0 name)
  list(GET parts 1 render)
  add_test(NAME web.report_${name}
    COMMAND ${CMAKE_COMMAND}
      -DFLEETPICK=$<TARGET_FILE:fleetpick>
      -DNODE=${FLEETPICK_NODE}
      "-DRENDER=${render}"
      -DOUT=${artifacts}/report-${name}.html
      -DSCREENSHOT=${artifacts}/report-${name}.png
      -DTEST_SCRIPT=${CMAKE_CURRENT_SOURCE_DIR}/report_test.mjs
      -P ${CMAKE_CURRENT_SOURCE_DIR}/run_report_test.cmake)
  set_tests_properties(web.report_${name} PROPERTIES
    TIMEOUT 600
    ENVIRONMENT "FLEETPICK_WEB_DIR=${PROJECT_SOURCE_DIR}/web")
endforeach()

# The live screens (docs/ui.md) against the real `fleetpick serve`, which the
# script starts itself (port 0) twice: a picker on a phone-sized page with a
# dashboard beside it, then the dashboard at 1,000 simulated robots (frame
# rate and stream size printed). Screenshots go to <build>/test-artifacts/.
add_test(NAME web.live_ui
  COMMAND ${FLEETPICK_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/live_ui_test.mjs
    --fleetpick $<TARGET_FILE:fleetpick> --artifacts ${artifacts}/live-ui)
set_tests_properties(web.live_ui PROPERTIES
  TIMEOUT 900
  ENVIRONMENT "FLEETPICK_WEB_DIR=${PROJECT_SOURCE_DIR}/web")
