fleetpick_module(NAME orders
  SOURCES orders.cpp
  DEPS fleetpick::warehouse fleetpick::core fmt::fmt)
