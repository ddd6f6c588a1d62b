fleetpick_test(NAME core_test SOURCES rng_test.cpp distribution_test.cpp csv_test.cpp sort_test.cpp chunked_table_test.cpp text_test.cpp DEPS fleetpick::core)
fleetpick_test(NAME safe_file_test SOURCES safe_file_test.cpp DEPS fleetpick::core)
