fleetpick_module(NAME routing
  SOURCES grid.cpp search.cpp oracle.cpp validate.cpp site_distances.cpp
  DEPS fleetpick::warehouse fmt::fmt Threads::Threads)
