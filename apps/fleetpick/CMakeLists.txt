add_executable(fleetpick main.cpp report_command.cpp layout_command.cpp simulate_command.cpp keys_command.cpp sweep_command.cpp
  serve_command.cpp replay_command.cpp output_paths.cpp progress.cpp scenario_warnings.cpp
  vda5050_command.cpp agv_sim_command.cpp)
target_link_libraries(fleetpick PRIVATE fleetpick::master fleetpick::vda5050 fleetpick::live fleetpick::report fleetpick::sim fleetpick::config fleetpick::routing fleetpick::warehouse CLI11::CLI11 fmt::fmt)
# --version prints the project version.
target_compile_definitions(fleetpick PRIVATE FLEETPICK_VERSION="${PROJECT_VERSION}")
fleetpick_warnings(fleetpick)
