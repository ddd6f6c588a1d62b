# The VDA 5050 module (src/fleetpick/vda5050): the pure protocol half, the
# MQTT client against a mosquitto started by the test (broker.h), and every
# message we produce validated by ajv against the official 2.1.0 schemas
# (validate.mjs; web/node_modules from web/package-lock.json).
find_program(FLEETPICK_MOSQUITTO mosquitto PATHS /usr/sbin REQUIRED)

fleetpick_test(NAME vda5050_protocol_test SOURCES protocol_test.cpp vehicle_sim_test.cpp latency_test.cpp
  DEPS fleetpick::vda5050)

fleetpick_test(NAME vda5050_mqtt_test SOURCES mqtt_test.cpp mqtt_pool_test.cpp DEPS fleetpick::vda5050)
target_compile_definitions(vda5050_mqtt_test PRIVATE MOSQUITTO_BIN="${FLEETPICK_MOSQUITTO}")

if(FLEETPICK_BUILD_WEB)
  find_program(FLEETPICK_NODE node REQUIRED)
  fleetpick_test(NAME vda5050_schema_test SOURCES schema_test.cpp DEPS fleetpick::vda5050)
  target_compile_definitions(vda5050_schema_test PRIVATE
    MOSQUITTO_BIN="${FLEETPICK_MOSQUITTO}"
    NODE_BIN="${FLEETPICK_NODE}"
    VALIDATE_MJS="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
    WEB_DIR="${PROJECT_SOURCE_DIR}/web")
  # ajv comes with web/node_modules, installed from web/package-lock.json.
  if(TARGET fleetpick_web_deps)
    add_dependencies(vda5050_schema_test fleetpick_web_deps)
  else()
    add_dependencies(vda5050_schema_test fleetpick_report)
  endif()
endif()

# broker-config and agv-sim as processes, against mosquitto with the
# generated ACL, driven by a master written in the test.
if(FLEETPICK_BUILD_WEB)
  fleetpick_test(NAME vda5050_agv_sim_test SOURCES agv_sim_test.cpp DEPS fleetpick::vda5050)
  target_compile_definitions(vda5050_agv_sim_test PRIVATE
    MOSQUITTO_BIN="${FLEETPICK_MOSQUITTO}"
    FLEETPICK_BIN="$<TARGET_FILE:fleetpick>"
    NODE_BIN="${FLEETPICK_NODE}"
    VALIDATE_MJS="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
    WEB_DIR="${PROJECT_SOURCE_DIR}/web")
  add_dependencies(vda5050_agv_sim_test fleetpick)
  if(TARGET fleetpick_web_deps)
    add_dependencies(vda5050_agv_sim_test fleetpick_web_deps)
  endif()
endif()

# agv-sim driven by a third-party master (npm vda-5050-lib, VDA 5050 2.0.0).
if(FLEETPICK_BUILD_WEB)
  fleetpick_test(NAME vda5050_interop_test SOURCES interop_test.cpp DEPS fleetpick::core)
  target_compile_definitions(vda5050_interop_test PRIVATE
    MOSQUITTO_BIN="${FLEETPICK_MOSQUITTO}"
    FLEETPICK_BIN="$<TARGET_FILE:fleetpick>"
    NODE_BIN="${FLEETPICK_NODE}"
    VALIDATE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  add_dependencies(vda5050_interop_test fleetpick)
  if(TARGET fleetpick_web_deps)
    add_dependencies(vda5050_interop_test fleetpick_web_deps)
  endif()
endif()

# End to end: `fleetpick serve --robots vda5050` (our master) drives 20
# agv-sim vehicles through mosquitto; the wire is validated by ajv.
if(FLEETPICK_BUILD_WEB)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(CPPHTTPLIB_VDA REQUIRED IMPORTED_TARGET cpp-httplib)
  fleetpick_test(NAME vda5050_serve_test SOURCES serve_vda_test.cpp
    DEPS fleetpick::vda5050 fleetpick::core nlohmann_json::nlohmann_json PkgConfig::CPPHTTPLIB_VDA)
  target_compile_definitions(vda5050_serve_test PRIVATE
    MOSQUITTO_BIN="${FLEETPICK_MOSQUITTO}"
    FLEETPICK_BIN="$<TARGET_FILE:fleetpick>"
    NODE_BIN="${FLEETPICK_NODE}"
    VALIDATE_MJS="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
    VDA_TEST_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    WEB_DIR="${PROJECT_SOURCE_DIR}/web")
  add_dependencies(vda5050_serve_test fleetpick)
  if(TARGET fleetpick_web_deps)
    add_dependencies(vda5050_serve_test fleetpick_web_deps)
  endif()
endif()

# The independent vehicle fleet (npm vda-5050-lib virtual AGVs with our
# waitForTrigger) driven by that library's master controller.
if(FLEETPICK_BUILD_WEB)
  fleetpick_test(NAME vda5050_virtual_fleet_test SOURCES virtual_fleet_test.cpp DEPS fleetpick::core)
  target_compile_definitions(vda5050_virtual_fleet_test PRIVATE
    MOSQUITTO_BIN="${FLEETPICK_MOSQUITTO}"
    NODE_BIN="${FLEETPICK_NODE}"
    VALIDATE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
  if(TARGET fleetpick_web_deps)
    add_dependencies(vda5050_virtual_fleet_test fleetpick_web_deps)
  endif()
endif()

# agv-sim --scenario (start on the induction station), visualization and the
# command latency summary, as a process against mosquitto.
if(FLEETPICK_BUILD_WEB)
  fleetpick_test(NAME vda5050_agv_sim_scenario_test SOURCES agv_sim_scenario_test.cpp
    DEPS fleetpick::vda5050 fleetpick::sim fleetpick::site)
  target_compile_definitions(vda5050_agv_sim_scenario_test PRIVATE
    MOSQUITTO_BIN="${FLEETPICK_MOSQUITTO}"
    FLEETPICK_BIN="$<TARGET_FILE:fleetpick>"
    NODE_BIN="${FLEETPICK_NODE}"
    VALIDATE_MJS="${CMAKE_CURRENT_SOURCE_DIR}/validate.mjs"
    WEB_DIR="${PROJECT_SOURCE_DIR}/web")
  add_dependencies(vda5050_agv_sim_scenario_test fleetpick)
  if(TARGET fleetpick_web_deps)
    add_dependencies(vda5050_agv_sim_scenario_test fleetpick_web_deps)
  endif()
endif()
