# Runs the real `fleetpick` binary on good and broken inputs: exit codes and messages.
fleetpick_test(NAME layout_cli_test SOURCES layout_cli_test.cpp DEPS fleetpick::warehouse)
target_compile_definitions(layout_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(layout_cli_test fleetpick)

fleetpick_test(NAME simulate_cli_test SOURCES simulate_cli_test.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(simulate_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(simulate_cli_test fleetpick)

# Run folders, manifests, verify-run, input/output checks, internal errors.
fleetpick_test(NAME output_cli_test SOURCES output_cli_test.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(output_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(output_cli_test fleetpick)

# SIGINT at 20 moments of a run: the folder holds one complete run, never a mix.
fleetpick_test(NAME run_interrupt_test SOURCES run_interrupt_test.cpp)
target_compile_definitions(run_interrupt_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(run_interrupt_test fleetpick)

# The CLI's progress lines and time formats (compiled from apps/fleetpick).
fleetpick_test(NAME cli_progress_test SOURCES progress_test.cpp ${PROJECT_SOURCE_DIR}/apps/fleetpick/progress.cpp
  DEPS fleetpick::core fmt::fmt)
target_include_directories(cli_progress_test PRIVATE ${PROJECT_SOURCE_DIR}/apps/fleetpick)

fleetpick_test(NAME scenario_cli_test SOURCES scenario_cli_test.cpp DEPS)
target_compile_definitions(scenario_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(scenario_cli_test fleetpick)

# `fleetpick sweep` and `fleetpick size`: option checks, run folder, size search.
fleetpick_test(NAME sweep_cli_test SOURCES sweep_cli_test.cpp DEPS nlohmann_json::nlohmann_json)
target_compile_definitions(sweep_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(sweep_cli_test fleetpick)

# `fleetpick serve` over loopback: every route, auth, errors, idempotency,
# the picker flow; twin = live; kill -9 durability (tests/server's harness).
pkg_check_modules(CPPHTTPLIB_TEST REQUIRED IMPORTED_TARGET cpp-httplib)
foreach(t serve_api_test serve_twin_test)
  fleetpick_test(NAME ${t} SOURCES ${t}.cpp DEPS fleetpick::core fleetpick::server nlohmann_json::nlohmann_json fmt::fmt PkgConfig::CPPHTTPLIB_TEST)
  target_compile_definitions(${t} PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
  add_dependencies(${t} fleetpick)
endforeach()

# `fleetpick serve --db postgresql://...` on the store tests' PostgreSQL
# cluster (tests/store/CMakeLists.txt starts it for the ctest run).
fleetpick_test(NAME serve_pg_test SOURCES serve_pg_test.cpp
  DEPS fleetpick::core fleetpick::store nlohmann_json::nlohmann_json fmt::fmt PkgConfig::CPPHTTPLIB_TEST
  PROPERTIES FIXTURES_REQUIRED store_pg
    ENVIRONMENT FLEETPICK_TEST_PG_DIR=${FLEETPICK_TEST_PG_DIR}
    ENVIRONMENT_MODIFICATION ${FLEETPICK_PG_LSAN_OPTIONS})
target_compile_definitions(serve_pg_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>"
  FLEETPICK_PG_CLUSTER_SCRIPT="${PROJECT_SOURCE_DIR}/tests/store/pg_cluster.sh")
add_dependencies(serve_pg_test fleetpick)

# `fleetpick replay` against a stand-in server: refused tokens, no server, SIGINT.
fleetpick_test(NAME replay_cli_test SOURCES replay_cli_test.cpp DEPS PkgConfig::CPPHTTPLIB_TEST)
target_compile_definitions(replay_cli_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(replay_cli_test fleetpick)
