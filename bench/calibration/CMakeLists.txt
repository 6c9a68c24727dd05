# Calibration service benchmarks: docs/benchmarks.md, section "Calibration service".
find_package(SQLite3 REQUIRED)
find_package(CLI11 REQUIRED)
add_executable(calibration_bench calibration_bench.cpp)
target_compile_options(calibration_bench PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(calibration_bench PRIVATE clearcert_calibration_service
                      clearcert_calibration_client SQLite::SQLite3 CLI11::CLI11)

# On a real PostgreSQL server it starts with the tests' harness (tests/calibration).
find_package(PostgreSQL REQUIRED)
find_package(spdlog REQUIRED)
add_executable(fleet_bench fleet_bench.cpp ${PROJECT_SOURCE_DIR}/tests/calibration/postgres_server.cpp)
target_include_directories(fleet_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration)
target_compile_options(fleet_bench PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(fleet_bench PRIVATE clearcert_calibration_service clearcert_calibration_client
                      PostgreSQL::PostgreSQL spdlog::spdlog CLI11::CLI11)
