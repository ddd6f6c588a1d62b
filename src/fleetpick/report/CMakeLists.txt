fleetpick_module(NAME report
  SOURCES report.cpp
  DEPS fleetpick::sim nlohmann_json::nlohmann_json fmt::fmt)
