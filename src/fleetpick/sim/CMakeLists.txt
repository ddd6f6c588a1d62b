fleetpick_module(NAME sim
  SOURCES engine.cpp records.cpp scenario.cpp scenario_schema.cpp simulator.cpp world.cpp metrics.cpp output.cpp run_folder.cpp compare.cpp stats.cpp sweep.cpp sizing.cpp
  DEPS fleetpick::controller fleetpick::site fleetpick::config fleetpick::dwell fleetpick::orders fleetpick::routing fleetpick::warehouse fleetpick::core yaml-cpp nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)
