fleetpick_module(NAME core
  SOURCES rng.cpp distribution.cpp csv.cpp text.cpp safe_file.cpp sha256.cpp sort.cpp time.cpp
  DEPS fmt::fmt OpenSSL::Crypto)
