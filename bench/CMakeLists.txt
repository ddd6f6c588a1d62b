# Benchmarks (Google Benchmark). Run with `make bench`; figures go to docs/benchmarks.md.
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cpp)
foreach(source ${bench_sources})
  get_filename_component(name ${source} NAME_WE)
  add_executable(${name} ${source})
  if(name STREQUAL "store_bench")
    # The store depends on core only, and so does its benchmark.
    target_link_libraries(${name} PRIVATE fleetpick::store benchmark::benchmark)
  else()
    target_link_libraries(${name} PRIVATE fleetpick::sim fleetpick::routing fleetpick::warehouse fleetpick::dwell fleetpick::orders benchmark::benchmark)
  endif()
  target_compile_definitions(${name} PRIVATE FLEETPICK_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  fleetpick_warnings(${name})
endforeach()

# Load on a real `fleetpick serve` over loopback (our own open-loop
# generator); scripts/bench runs it with the built binary.
add_executable(serve_load serve_load.cpp)
target_link_libraries(serve_load PRIVATE fleetpick::server nlohmann_json::nlohmann_json fmt::fmt Threads::Threads)
fleetpick_warnings(serve_load)
