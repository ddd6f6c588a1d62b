# fleetpick_vda5050: the VDA 5050 protocol (messages, codec, topics, order
# builder, state tracker), its MQTT client over libmosquitto, and the
# simulated vehicle of `fleetpick agv-sim` (docs/vda5050.md). No dependency
# on sim/ or live/: the robot adapter that uses it lives there.
find_package(PkgConfig REQUIRED)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)

fleetpick_module(NAME vda5050
  SOURCES codec.cpp topics.cpp order_builder.cpp state_tracker.cpp mqtt_client.cpp
          broker_config.cpp vehicle_sim.cpp
  DEPS fleetpick::geometry fleetpick::core nlohmann_json::nlohmann_json fmt::fmt
       PkgConfig::MOSQUITTO OpenSSL::Crypto Threads::Threads)
# agv-sim's command latency (latency.h) and its polled MQTT clients
# (mqtt_pool.h: many vehicles on a few network threads).
target_sources(fleetpick_vda5050 PRIVATE latency.cpp mqtt_pool.cpp)
