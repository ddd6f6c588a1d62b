# The HTTP layer (src/fleetpick/server): in-process over loopback against a
# recording test double (fake_site_service.h), and the route table against
# docs/api/openapi.yaml.
fleetpick_test(NAME server_test
  SOURCES openapi_test.cpp http_test.cpp auth_test.cpp json_io_test.cpp event_hub_test.cpp
          log_test.cpp screens_test.cpp
  DEPS fleetpick::server yaml-cpp)

# The real-process harness (serve_process.h) for the API tests against
# `fleetpick serve`; tested here with a stand-in binary.
add_executable(fake_serve fake_serve.cpp)
target_link_libraries(fake_serve PRIVATE fleetpick::server)
target_include_directories(fake_serve PRIVATE ${PROJECT_SOURCE_DIR}/tests)
fleetpick_warnings(fake_serve)

fleetpick_test(NAME serve_process_test SOURCES serve_process_test.cpp DEPS fleetpick::server)
target_compile_definitions(serve_process_test PRIVATE FAKE_SERVE_BIN="$<TARGET_FILE:fake_serve>")
add_dependencies(serve_process_test fake_serve)

# The document against the OpenAPI 3.1 schema itself, where Python has
# openapi-spec-validator (pip); without it the route-table checks above
# still run.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(Python3_FOUND)
  execute_process(COMMAND ${Python3_EXECUTABLE} -c "import openapi_spec_validator"
                  RESULT_VARIABLE no_openapi_validator OUTPUT_QUIET ERROR_QUIET)
  if(no_openapi_validator EQUAL 0)
    add_test(NAME openapi_spec_valid
             COMMAND ${Python3_EXECUTABLE} -m openapi_spec_validator
                     ${PROJECT_SOURCE_DIR}/docs/api/openapi.yaml)
  else()
    message(STATUS "openapi-spec-validator not found: docs/api/openapi.yaml is not schema-checked")
  endif()
endif()

# The contract: the real `fleetpick serve` (the twin) driven through a
# session, every JSON response and event validated by Ajv against the
# schema the document declares for its operation and status, and every
# operation called (openapi_contract_test.mjs; docs/testing.md). ajv,
# ajv-formats and js-yaml come from web/node_modules, which the fleetpick
# target's build installs from web/package-lock.json.
if(FLEETPICK_BUILD_WEB)
  find_program(FLEETPICK_NODE node REQUIRED)
  add_test(NAME openapi_contract
    COMMAND ${FLEETPICK_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/openapi_contract_test.mjs
      --fleetpick $<TARGET_FILE:fleetpick>)
  set_tests_properties(openapi_contract PROPERTIES
    TIMEOUT 300
    ENVIRONMENT "FLEETPICK_WEB_DIR=${PROJECT_SOURCE_DIR}/web")
endif()
