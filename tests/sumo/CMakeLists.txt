# The SUMO world: the FCD conversion and the recording format without SUMO, then real SUMO runs
# (determinism, removal of teleported vehicles, nothing half-written) and the test world the
# other suites replay.
find_package(nlohmann_json REQUIRED)
clearcert_add_test(NAME sumo_tests
  SOURCES fcd_test.cpp recording_writer_test.cpp world_test.cpp
  LIBS clearcert_sumo clearcert_replay nlohmann_json::nlohmann_json WORLD)
target_compile_definitions(sumo_tests PRIVATE
  CLEARCERT_SUMO_SITES="${PROJECT_SOURCE_DIR}/sumo/sites")

# A machine without SUMO gets an error naming the program and the package.
if(TARGET clearcert)
  clearcert_add_cli_test(NAME simulate_cli_without_sumo STATUS 1
    OUTPUT "sumo: not found on PATH; install the Debian package 'sumo'"
    ARGS simulate --out ${CMAKE_CURRENT_BINARY_DIR}/no-sumo --minutes 1 --quiet)
  set_tests_properties(simulate_cli_without_sumo PROPERTIES
    ENVIRONMENT "PATH=${CMAKE_CURRENT_BINARY_DIR}/empty-path")
  clearcert_add_cli_test(NAME simulate_cli_bad_minutes STATUS 2
    OUTPUT "invalid argument: --minutes: must be a positive number of minutes"
    ARGS simulate --out ${CMAKE_CURRENT_BINARY_DIR}/bad --minutes -3 --quiet)
  clearcert_add_cli_test(NAME simulate_cli_missing_sites_dir STATUS 2
    OUTPUT "clearcert: --sites-dir: Directory does not exist"
    ARGS simulate --out ${CMAKE_CURRENT_BINARY_DIR}/bad --sites-dir
         ${CMAKE_CURRENT_BINARY_DIR}/no-such-sites --quiet)
endif()

# What simulate must not do to a user's files and its worlds to a replay (world_safety_test.cpp).
if(TARGET clearcert)
  clearcert_add_test(NAME sumo_world_safety_tests SOURCES world_safety_test.cpp
    LIBS clearcert_sumo clearcert_replay nlohmann_json::nlohmann_json)
  target_compile_definitions(sumo_world_safety_tests PRIVATE
    CLEARCERT_SUMO_SITES="${PROJECT_SOURCE_DIR}/sumo/sites" CLEARCERT_CLI="$<TARGET_FILE:clearcert>")
  add_dependencies(sumo_world_safety_tests clearcert)
endif()
