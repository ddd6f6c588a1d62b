# One PostgreSQL cluster per ctest run (pg_cluster.sh; docs/testing.md): the
# fixture tests start and stop it, the tests that need it find it through
# FLEETPICK_TEST_PG_DIR. Run by hand, store_test starts a cluster of its own.
string(MD5 fleetpick_pg_hash "${CMAKE_BINARY_DIR}")
string(SUBSTRING "${fleetpick_pg_hash}" 0 10 fleetpick_pg_hash)
set(FLEETPICK_TEST_PG_DIR "/tmp/fleetpick-pg-${fleetpick_pg_hash}")
set(FLEETPICK_TEST_PG_DIR "${FLEETPICK_TEST_PG_DIR}" PARENT_SCOPE)  # tests/apps: serve_pg_test
set(fleetpick_pg_script "${CMAKE_CURRENT_SOURCE_DIR}/pg_cluster.sh")
# libpqxx's leak on a broken connection (lsan.supp); harmless without ASan. An
# ENVIRONMENT_MODIFICATION of its own: gtest_discover_tests splits a list
# given to ENVIRONMENT.
set(FLEETPICK_PG_LSAN_OPTIONS "LSAN_OPTIONS=set:suppressions=${CMAKE_CURRENT_SOURCE_DIR}/lsan.supp")
set(FLEETPICK_PG_LSAN_OPTIONS "${FLEETPICK_PG_LSAN_OPTIONS}" PARENT_SCOPE)  # tests/apps
add_test(NAME store_pg_cluster_start COMMAND ${fleetpick_pg_script} start ${FLEETPICK_TEST_PG_DIR})
add_test(NAME store_pg_cluster_stop COMMAND ${fleetpick_pg_script} stop ${FLEETPICK_TEST_PG_DIR})
set_tests_properties(store_pg_cluster_start PROPERTIES FIXTURES_SETUP store_pg TIMEOUT 120)
set_tests_properties(store_pg_cluster_stop PROPERTIES FIXTURES_CLEANUP store_pg TIMEOUT 60)

# The contract tests run on both stores (order_store_test.cpp); PostgreSQL's
# own in pg_store_test.cpp. Only the tests that use PostgreSQL require the
# cluster, so that without PostgreSQL the SQLite ones still run: those named
# by FLEETPICK_PG_TESTS (a gtest filter: the tests parametrised on the
# PostgreSQL backend, and the suite on clusters of its own). The others run
# with FLEETPICK_TEST_NO_PG set, and pg_test_cluster.h fails a test among
# them that asks for PostgreSQL all the same, naming this filter. (Changing
# the filter takes effect when store_test is built: discovery runs then.)
set(FLEETPICK_PG_TESTS "*/Postgres:PgStoreOutage.*")
fleetpick_test(NAME store_test NO_DISCOVER
  SOURCES order_store_test.cpp migration_test.cpp pg_store_test.cpp
  DEPS fleetpick::store SQLite::SQLite3)
gtest_discover_tests(store_test DISCOVERY_TIMEOUT 60 TEST_FILTER "${FLEETPICK_PG_TESTS}"
  PROPERTIES TIMEOUT 600 FIXTURES_REQUIRED store_pg
    ENVIRONMENT FLEETPICK_TEST_PG_DIR=${FLEETPICK_TEST_PG_DIR}
    ENVIRONMENT_MODIFICATION ${FLEETPICK_PG_LSAN_OPTIONS})
gtest_discover_tests(store_test DISCOVERY_TIMEOUT 60 TEST_FILTER "-${FLEETPICK_PG_TESTS}"
  PROPERTIES TIMEOUT 600
    ENVIRONMENT FLEETPICK_TEST_NO_PG=1
    ENVIRONMENT_MODIFICATION ${FLEETPICK_PG_LSAN_OPTIONS})
target_compile_definitions(store_test PRIVATE FLEETPICK_PG_CLUSTER_SCRIPT="${fleetpick_pg_script}")
# Many threads, and child processes killed with SIGKILL mid-write.
fleetpick_test(NAME store_durability_test SOURCES durability_test.cpp DEPS fleetpick::store)
target_compile_definitions(store_durability_test PRIVATE FLEETPICK_PG_CLUSTER_SCRIPT="${fleetpick_pg_script}")
