fleetpick_module(NAME routing
  SOURCES routing.cpp
  DEPS fleetpick::warehouse fmt::fmt)
