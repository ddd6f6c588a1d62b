fleetpick_module(NAME dwell
  SOURCES policy.cpp
  DEPS fleetpick::geometry fleetpick::core)
