# The `clearcert` command: offline replay and the operator's client of the calibration service.
# Each subcommand lives in its own file and registers itself on the CLI11 app.
find_package(CLI11 REQUIRED)
add_executable(clearcert main.cpp replay_command.cpp closed_loop_command.cpp simulate_command.cpp calib_command.cpp)
target_compile_options(clearcert PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(clearcert PRIVATE clearcert::core CLI11::CLI11
  clearcert_replay clearcert_sumo clearcert_calibration_client)
install(TARGETS clearcert RUNTIME DESTINATION bin)
