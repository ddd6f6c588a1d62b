fleetpick_module(NAME core
  SOURCES rng.cpp distribution.cpp csv.cpp text.cpp
  DEPS fmt::fmt)
