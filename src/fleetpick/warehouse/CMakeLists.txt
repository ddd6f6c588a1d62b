fleetpick_module(NAME warehouse
  SOURCES model.cpp
  DEPS fleetpick::geometry fleetpick::core yaml-cpp fmt::fmt)
