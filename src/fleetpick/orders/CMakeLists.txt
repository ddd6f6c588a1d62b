fleetpick_module(NAME orders
  SOURCES stream.cpp sequencing.cpp
  DEPS fleetpick::warehouse fleetpick::core fmt::fmt)
