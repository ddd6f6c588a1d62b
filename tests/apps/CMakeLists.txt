# Runs the real `fleetpick` binary on good and broken inputs: exit codes and messages.
fleetpick_test(NAME layout_cli_test SOURCES layout_cli_test.cpp DEPS fleetpick::warehouse)
target_compile_definitions(layout_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(layout_cli_test fleetpick)

fleetpick_test(NAME simulate_cli_test SOURCES simulate_cli_test.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(simulate_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(simulate_cli_test fleetpick)
