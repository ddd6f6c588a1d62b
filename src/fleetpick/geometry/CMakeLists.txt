fleetpick_module(NAME geometry SOURCES geometry.cpp DEPS fleetpick::core)
