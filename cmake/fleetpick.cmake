# Shared build rules: one library per module, warnings everywhere.

function(fleetpick_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic)
  if(FLEETPICK_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()

# fleetpick_module(NAME name SOURCES ... DEPS ...)
# Creates the library fleetpick_<name> (alias fleetpick::<name>); headers are
# included as "fleetpick/<name>/x.h" from src/.
function(fleetpick_module)
  cmake_parse_arguments(M "" "NAME" "SOURCES;DEPS" ${ARGN})
  set(target fleetpick_${M_NAME})
  add_library(${target} STATIC ${M_SOURCES})
  add_library(fleetpick::${M_NAME} ALIAS ${target})
  target_include_directories(${target} PUBLIC ${PROJECT_SOURCE_DIR}/src)
  target_link_libraries(${target} PUBLIC ${M_DEPS})
  fleetpick_warnings(${target})
endfunction()

# fleetpick_test(NAME name SOURCES ... DEPS ...)
function(fleetpick_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;DEPS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_include_directories(${T_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${T_NAME} PRIVATE
    FLEETPICK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  fleetpick_warnings(${T_NAME})
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()
