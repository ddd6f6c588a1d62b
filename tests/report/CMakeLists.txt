fleetpick_test(NAME report_test SOURCES html_report_test.cpp report_json_test.cpp report_data_test.cpp
               DEPS fleetpick::report)

# `fleetpick report --data` on broken input, through the real binary.
fleetpick_test(NAME report_cli_test SOURCES report_cli_test.cpp DEPS fleetpick::core)
target_compile_definitions(report_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(report_cli_test fleetpick)
