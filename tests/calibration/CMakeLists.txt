# Calibration service tests: real servers on 127.0.0.1 (ephemeral ports), real SQLite files.
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
set(_calib_libs clearcert_calibration_service clearcert_calibration_client SQLite::SQLite3
                spdlog::spdlog)

clearcert_add_test(NAME calibration_service_test SOURCES service_test.cpp support.cpp
                   LIBS ${_calib_libs})
