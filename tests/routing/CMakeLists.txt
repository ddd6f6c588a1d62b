fleetpick_test(NAME routing_test
  SOURCES grid_test.cpp search_test.cpp distance_test.cpp oracle_test.cpp validate_test.cpp
    site_distances_test.cpp
  DEPS fleetpick::routing)
