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

# Test code is compiled with less optimisation than the libraries it tests:
# the test files are over half of the build (gtest and gmock templates,
# compiled twice in CI: release and ASan), and none of them is a hot path.
# Release -O3 -> -O1 cuts a test file's compile time by a third, ASan's
# -O1 -> -O0 by almost half (tests/controller/controller_test.cpp: 11.8 s ->
# 8.0 s, 24.9 s -> 13.7 s). The libraries, and so what the tests exercise,
# keep their preset's flags. Empty: the build type's flags (Debug keeps -O0).
if(CMAKE_BUILD_TYPE STREQUAL "Release")
  set(fleetpick_test_opt_default "-O1")
else()
  set(fleetpick_test_opt_default "")
endif()
set(FLEETPICK_TEST_OPT "${fleetpick_test_opt_default}" CACHE STRING
    "Optimisation flags for test code (after the build type's, so they win)")

# fleetpick_test(NAME name SOURCES ... DEPS ... [PROPERTIES prop value ...]
#                [NO_DISCOVER])
# PROPERTIES: more ctest properties of every discovered test (e.g. fixtures).
# NO_DISCOVER: the caller runs gtest_discover_tests itself (e.g. twice, with
# complementary TEST_FILTERs that get different properties).
function(fleetpick_test)
  cmake_parse_arguments(T "NO_DISCOVER" "NAME" "SOURCES;DEPS;PROPERTIES" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_link_libraries(${T_NAME} PRIVATE ${T_DEPS} GTest::gtest GTest::gmock GTest::gtest_main)
  target_include_directories(${T_NAME} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  target_compile_definitions(${T_NAME} PRIVATE
    FLEETPICK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  fleetpick_warnings(${T_NAME})
  if(FLEETPICK_TEST_OPT)
    separate_arguments(test_opt UNIX_COMMAND "${FLEETPICK_TEST_OPT}")
    target_compile_options(${T_NAME} PRIVATE ${test_opt})
  endif()
  if(NOT T_NO_DISCOVER)
    gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${T_PROPERTIES})
  endif()
endfunction()
