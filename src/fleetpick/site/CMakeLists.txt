# fleetpick_site: the immutable site (warehouse, grid, all-pairs distances)
# that the controller, the simulated world and the live server share.
fleetpick_module(NAME site
  SOURCES layout.cpp site_model.cpp
  DEPS fleetpick::orders fleetpick::routing fleetpick::warehouse fleetpick::core fmt::fmt)
