fleetpick_test(NAME sim_test
  SOURCES engine_test.cpp scenario_test.cpp simulator_test.cpp queueing_test.cpp compare_test.cpp
  DEPS fleetpick::sim fleetpick::report)
