# Runs one browser-test case: write the report with the fleetpick binary, then
# run the Playwright test on it. Invoked by CTest with -D:
#   FLEETPICK    the binary
#   RENDER       its arguments before the output path, as one string
#                (default: "report --data ${DATA} --out"), e.g.
#                "simulate --report" for a report of the default scenario
#   OUT          the HTML file to write; SCREENSHOT the PNG to save
#   NODE, TEST_SCRIPT  node and tests/web/report_test.mjs
if(NOT DEFINED RENDER)
  set(RENDER "report --data ${DATA} --out")
endif()
separate_arguments(render_args UNIX_COMMAND "${RENDER}")
get_filename_component(out_dir ${OUT} DIRECTORY)
file(MAKE_DIRECTORY ${out_dir})
execute_process(COMMAND ${FLEETPICK} ${render_args} ${OUT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "fleetpick ${RENDER} ${OUT} failed (${rc})")
endif()
execute_process(COMMAND ${NODE} ${TEST_SCRIPT} ${OUT} --screenshot ${SCREENSHOT} RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "browser test failed on ${OUT} (${rc})")
endif()
