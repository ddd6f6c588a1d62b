fleetpick_module(NAME config
  SOURCES yaml.cpp
  DEPS fleetpick::geometry fleetpick::core yaml-cpp fmt::fmt)
