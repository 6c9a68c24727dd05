# Calibration service benchmarks: docs/benchmarks.md, section "Calibration service".
find_package(SQLite3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(PostgreSQL REQUIRED)
# The real PostgreSQL server of the tests (tests/calibration/postgres_server.hpp), compiled in;
# and the service's private calibration.hpp, to time the freeze's two paths without gRPC.
add_executable(calibration_bench calibration_bench.cpp bench_support.cpp
               ${PROJECT_SOURCE_DIR}/tests/calibration/postgres_server.cpp)
target_compile_options(calibration_bench PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(calibration_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)
target_link_libraries(calibration_bench PRIVATE clearcert_calibration_service
                      clearcert_calibration_client SQLite::SQLite3 CLI11::CLI11
                      PostgreSQL::PostgreSQL)

# The fleet store on PostgreSQL (2 replicas, raw COPY alongside), on the tests' real server.
find_package(spdlog REQUIRED)
add_executable(fleet_bench fleet_bench.cpp bench_support.cpp ${PROJECT_SOURCE_DIR}/tests/calibration/postgres_server.cpp)
target_include_directories(fleet_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration)
target_compile_options(fleet_bench PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(fleet_bench PRIVATE clearcert_calibration_service clearcert_calibration_client
                      PostgreSQL::PostgreSQL spdlog::spdlog CLI11::CLI11)

# The coverage monitor: the martingale, a pass over 10^4 sessions, ingest with it on and off.
add_executable(monitor_bench monitor_bench.cpp bench_support.cpp
               ${PROJECT_SOURCE_DIR}/tests/calibration/postgres_server.cpp)
target_compile_options(monitor_bench PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(monitor_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)
target_link_libraries(monitor_bench PRIVATE clearcert_calibration_service
                      clearcert_calibration_client PostgreSQL::PostgreSQL spdlog::spdlog
                      CLI11::CLI11)

# WatchCalibration with many open streams: idle cost and alias fan-out (SQLite or PostgreSQL).
add_executable(watch_bench watch_bench.cpp bench_support.cpp
               ${PROJECT_SOURCE_DIR}/tests/calibration/postgres_server.cpp)
target_compile_options(watch_bench PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(watch_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests/calibration)
target_link_libraries(watch_bench PRIVATE clearcert_calibration_service
                      clearcert_calibration_client PostgreSQL::PostgreSQL spdlog::spdlog
                      CLI11::CLI11)
