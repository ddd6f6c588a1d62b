fleetpick_module(NAME warehouse
  SOURCES model.cpp generator.cpp tables.cpp layout_io.cpp ros_map.cpp validate.cpp
          summary.cpp render.cpp
  DEPS fleetpick::config fleetpick::geometry fleetpick::core yaml-cpp fmt::fmt PNG::PNG)
