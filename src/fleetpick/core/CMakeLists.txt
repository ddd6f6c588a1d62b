fleetpick_module(NAME core
  SOURCES rng.cpp distribution.cpp csv.cpp
  DEPS fmt::fmt)
