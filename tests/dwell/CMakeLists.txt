fleetpick_test(NAME dwell_test
  SOURCES fig9_test.cpp policy_test.cpp population_rules_test.cpp gates_test.cpp
          expected_gain_test.cpp
  DEPS fleetpick::dwell)
