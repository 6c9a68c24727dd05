# Calibration service benchmarks: docs/benchmarks.md, section "Calibration service".
find_package(SQLite3 REQUIRED)
find_package(CLI11 REQUIRED)
add_executable(calibration_bench calibration_bench.cpp)
target_compile_options(calibration_bench PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(calibration_bench PRIVATE clearcert_calibration_service
                      clearcert_calibration_client SQLite::SQLite3 CLI11::CLI11)
