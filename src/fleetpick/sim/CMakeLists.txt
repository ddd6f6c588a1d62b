fleetpick_module(NAME sim
  SOURCES engine.cpp scenario.cpp site_loader.cpp simulator.cpp metrics.cpp output.cpp compare.cpp
  DEPS fleetpick::dwell fleetpick::orders fleetpick::routing fleetpick::warehouse fleetpick::core yaml-cpp nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)
