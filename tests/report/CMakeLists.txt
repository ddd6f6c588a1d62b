fleetpick_test(NAME report_test SOURCES html_report_test.cpp DEPS fleetpick::report)
