fleetpick_test(NAME warehouse_test
  SOURCES model_test.cpp generator_test.cpp layout_io_test.cpp ros_map_test.cpp validate_test.cpp
          render_test.cpp
  DEPS fleetpick::warehouse)
