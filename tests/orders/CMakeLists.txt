fleetpick_test(NAME orders_test
  SOURCES sequencing_test.cpp stream_test.cpp orders_csv_test.cpp alias_test.cpp
  DEPS fleetpick::orders)

# The orders CSV findings end to end: `fleetpick simulate` exits 1 naming
# the file, line and column.
fleetpick_test(NAME orders_cli_test SOURCES orders_cli_test.cpp DEPS fleetpick::core)
target_compile_definitions(orders_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(orders_cli_test fleetpick)
