# fleetpick_master: the VDA 5050 master control, the live::RobotAdapter of a
# fleet behind an MQTT broker (`fleetpick serve --robots vda5050`,
# docs/vda5050.md).
fleetpick_module(NAME master
  SOURCES master.cpp
  DEPS fleetpick::vda5050 fleetpick::live fleetpick::site fleetpick::controller fleetpick::core
       spdlog::spdlog fmt::fmt Threads::Threads)
