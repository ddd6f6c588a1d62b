# The VDA 5050 master (src/fleetpick/master) in process, against a mosquitto
# the test starts (tests/vda5050/broker.h), with a hand-played vehicle.
find_program(FLEETPICK_MOSQUITTO_MASTER mosquitto PATHS /usr/sbin REQUIRED)
fleetpick_test(NAME master_test SOURCES master_test.cpp
  DEPS fleetpick::master fleetpick::sim spdlog::spdlog)
target_compile_definitions(master_test PRIVATE MOSQUITTO_BIN="${FLEETPICK_MOSQUITTO_MASTER}")
