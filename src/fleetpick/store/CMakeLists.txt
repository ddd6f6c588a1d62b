fleetpick_module(NAME store
  SOURCES order_store.cpp store_rules.cpp group_committer.cpp sqlite_db.cpp sqlite_schema.cpp sqlite_store.cpp
  DEPS fleetpick::core fleetpick::orders SQLite::SQLite3 fmt::fmt Threads::Threads)

# PostgreSQL (--db postgresql://...): libpqxx 6.4 over libpq.
find_package(PkgConfig REQUIRED)
pkg_check_modules(PQXX REQUIRED IMPORTED_TARGET libpqxx libpq)
target_sources(fleetpick_store PRIVATE pg_store.cpp)
target_link_libraries(fleetpick_store PUBLIC PkgConfig::PQXX)
