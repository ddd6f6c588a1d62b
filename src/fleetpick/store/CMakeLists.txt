fleetpick_module(NAME store
  SOURCES order_store.cpp store_rules.cpp group_committer.cpp sqlite_db.cpp sqlite_schema.cpp sqlite_store.cpp
  DEPS fleetpick::core SQLite::SQLite3 fmt::fmt Threads::Threads)
