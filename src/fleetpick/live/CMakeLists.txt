fleetpick_module(NAME live
  SOURCES site_clock.cpp live_site.cpp scripted_fleet.cpp
  DEPS fleetpick::server fleetpick::store fleetpick::sim fleetpick::controller fleetpick::site fleetpick::core spdlog::spdlog fmt::fmt Threads::Threads)
