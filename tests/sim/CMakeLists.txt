fleetpick_test(NAME sim_test
  SOURCES engine_test.cpp scenario_test.cpp scenario_schema_test.cpp simulator_test.cpp queueing_test.cpp compare_test.cpp
  DEPS fleetpick::sim fleetpick::report)

# Byte-for-byte golden outputs (tests/sim/golden, scripts/update-golden), in
# process and through the CLI.
fleetpick_test(NAME golden_test SOURCES golden_test.cpp DEPS fleetpick::sim)
target_compile_definitions(golden_test PRIVATE FLEETPICK_BIN="$<TARGET_FILE:fleetpick>")
add_dependencies(golden_test fleetpick)

# check_invariants on hand-built results, and Kpis lookup.
fleetpick_test(NAME sim_checks_test SOURCES invariants_test.cpp kpis_test.cpp DEPS fleetpick::sim)

# Run folders: manifest, commit protocol, verify (sim/run_folder.h).
fleetpick_test(NAME run_folder_test SOURCES run_folder_test.cpp DEPS fleetpick::sim)

# Sweeps and sizing (sim/sweep.h, sim/sizing.h) on a small, short scenario.
fleetpick_test(NAME sweep_test SOURCES sweep_test.cpp DEPS fleetpick::sim fleetpick::report)

# The steppable world (sim/world.h): stepping = simulate(), live orders,
# external pickers, the observer.
fleetpick_test(NAME world_test SOURCES world_test.cpp DEPS fleetpick::sim)

# Idle pickers patrolling their beat (pickers.patrol), and the warm-up window
# of the KPIs (warm_up).
fleetpick_test(NAME patrol_test SOURCES patrol_test.cpp DEPS fleetpick::sim)
fleetpick_test(NAME warm_up_test SOURCES warm_up_test.cpp DEPS fleetpick::sim)

# The M/M/c model (bench/scenarios/mmc.yaml's keys) against Erlang C, and
# M/G/1 with general pick times against Pollaczek-Khinchine.
fleetpick_test(NAME mmc_test SOURCES mmc_test.cpp DEPS fleetpick::sim)
# Picker dispatch on arrival = the nearest idle picker (the idle index).
fleetpick_test(NAME dispatch_test SOURCES dispatch_test.cpp DEPS fleetpick::sim)
# Robots in aisles (traffic.model: zones): exact blocked time, deadlock
# freedom on one-lane layouts, determinism, invariants on every shipped
# scenario; per-stop dock and departure times.
fleetpick_test(NAME traffic_test SOURCES traffic_test.cpp DEPS fleetpick::sim)

# Several induction and packing stations: the station rule, both stations
# used, per-station KPIs, invariants on every shipped scenario.
fleetpick_test(NAME stations_test SOURCES stations_test.cpp DEPS fleetpick::sim)

# Charging: hand-computed charge times, a charger queue, an 8 h shift with
# the availability lost, determinism, invariants on every shipped scenario.
fleetpick_test(NAME charging_test SOURCES charging_test.cpp DEPS fleetpick::sim)

# Staffed stations: a staff member away picking serves after its pick and
# the walk back, staff 0 = no keys, fewer staff = longer queues, determinism,
# the staff's books, invariants on every shipped scenario, the refusals.
fleetpick_test(NAME station_staff_test SOURCES station_staff_test.cpp DEPS fleetpick::sim)

# Records streamed as they finish (sim/records.h): the reorder buffer, the
# in-memory outputs byte for byte on every shipped scenario and with
# traffic, charging and two stations, the streamed run folder, the peak.
fleetpick_test(NAME streaming_test SOURCES streaming_test.cpp DEPS fleetpick::sim fleetpick::report)
