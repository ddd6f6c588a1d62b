# The live site (src/fleetpick/live) in process: a LiveSite whose robots are a
# RobotAdapter (live::ScriptedFleet), not the world's simulated fleet.
fleetpick_test(NAME live_adapter_test SOURCES scripted_fleet_test.cpp live_adapter_test.cpp
  DEPS fleetpick::live fleetpick::store fleetpick::sim spdlog::spdlog)

# list_orders while the store lags the controller (its queued writes held).
fleetpick_test(NAME live_list_test SOURCES live_list_test.cpp
  DEPS fleetpick::live fleetpick::store fleetpick::sim spdlog::spdlog)

# The twin's staffed stations as the API shows them (at_station).
fleetpick_test(NAME live_staff_test SOURCES live_staff_test.cpp
  DEPS fleetpick::live fleetpick::store fleetpick::sim spdlog::spdlog)

# A restart of the twin on the same store: recovery, then the store follows.
fleetpick_test(NAME live_restart_test SOURCES live_restart_test.cpp
  DEPS fleetpick::live fleetpick::store fleetpick::sim spdlog::spdlog)
