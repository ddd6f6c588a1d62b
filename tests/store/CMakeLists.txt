fleetpick_test(NAME store_test
  SOURCES order_store_test.cpp migration_test.cpp
  DEPS fleetpick::store SQLite::SQLite3)
# Many threads, and child processes killed with SIGKILL mid-write.
fleetpick_test(NAME store_durability_test SOURCES durability_test.cpp DEPS fleetpick::store)
