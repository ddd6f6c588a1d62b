fleetpick_test(NAME dwell_test SOURCES fig9_test.cpp policy_test.cpp DEPS fleetpick::dwell)
