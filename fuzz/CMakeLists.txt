# libFuzzer targets, one per parser (docs/fuzzing.md). Configured by the
# `fuzz` preset, which compiles every library with
# -fsanitize=fuzzer-no-link,address,undefined; the targets here add libFuzzer's
# main with -fsanitize=fuzzer. scripts/fuzz runs them (`make fuzz`).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(FATAL_ERROR "FLEETPICK_BUILD_FUZZ needs clang for libFuzzer: use `cmake --preset fuzz`")
endif()

set(fuzz_targets)
# fleetpick_fuzz_target(<name> DEPS ...): fuzz_<name> from fuzz_<name>.cpp.
function(fleetpick_fuzz_target name)
  cmake_parse_arguments(F "" "" "DEPS" ${ARGN})
  set(target fuzz_${name})
  add_executable(${target} fuzz_${name}.cpp)
  target_link_libraries(${target} PRIVATE ${F_DEPS})
  target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${target} PRIVATE FLEETPICK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(${target} PRIVATE -fsanitize=fuzzer)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  fleetpick_warnings(${target})
  set(fuzz_targets ${fuzz_targets} ${target} PARENT_SCOPE)
endfunction()

fleetpick_fuzz_target(scenario_yaml DEPS fleetpick::sim)
fleetpick_fuzz_target(scenario_set DEPS fleetpick::sim)
fleetpick_fuzz_target(layout_yaml DEPS fleetpick::warehouse)
fleetpick_fuzz_target(layout_tables DEPS fleetpick::warehouse)
fleetpick_fuzz_target(ros_map_yaml DEPS fleetpick::warehouse)
fleetpick_fuzz_target(pgm DEPS fleetpick::warehouse)
fleetpick_fuzz_target(png DEPS fleetpick::warehouse)
fleetpick_fuzz_target(orders_csv DEPS fleetpick::orders fleetpick::warehouse)
fleetpick_fuzz_target(report_json DEPS fleetpick::report)
fleetpick_fuzz_target(vda5050_messages DEPS fleetpick::vda5050)
fleetpick_fuzz_target(api_requests DEPS fleetpick::server)

# What the `fuzz` build preset builds: the targets and the libraries they use.
add_custom_target(fuzz_targets)
add_dependencies(fuzz_targets ${fuzz_targets})
