# fleetpick_controller: every decision of the site (controller.h), shared by
# the simulated world (sim/) and the live server (server/).
fleetpick_module(NAME controller
  SOURCES controller.cpp picker_estimator.cpp
  DEPS fleetpick::site fleetpick::dwell fleetpick::orders fleetpick::core fmt::fmt)
