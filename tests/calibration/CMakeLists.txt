# Calibration service tests: real servers on 127.0.0.1 (ephemeral ports), real SQLite files.
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
set(_calib_libs clearcert_calibration_service clearcert_calibration_client SQLite::SQLite3
                spdlog::spdlog)

clearcert_add_test(NAME calibration_service_test SOURCES service_test.cpp support.cpp
                   LIBS ${_calib_libs})
clearcert_add_test(NAME calibration_concurrency_test SOURCES concurrency_test.cpp support.cpp
                   LIBS ${_calib_libs})
clearcert_add_test(NAME calibration_tls_test SOURCES tls_test.cpp support.cpp LIBS ${_calib_libs})
clearcert_add_test(NAME calibration_crash_test SOURCES crash_test.cpp support.cpp
                   LIBS ${_calib_libs})
target_compile_definitions(calibration_crash_test PRIVATE
  CLEARCERT_CALIBRATION_BINARY="$<TARGET_FILE:clearcert-calibration>")
add_dependencies(calibration_crash_test clearcert-calibration)

# Through the real CLI, when it is part of the build.
if(TARGET clearcert)
  find_package(nlohmann_json REQUIRED)
  clearcert_add_test(NAME calibration_replay_test SOURCES replay_roundtrip_test.cpp support.cpp
                     LIBS ${_calib_libs} nlohmann_json::nlohmann_json)
  target_compile_definitions(calibration_replay_test PRIVATE
    CLEARCERT_CLI_BINARY="$<TARGET_FILE:clearcert>")
  add_dependencies(calibration_replay_test clearcert)
endif()
clearcert_add_test(NAME calibration_backup_test SOURCES backup_test.cpp support.cpp
                   LIBS ${_calib_libs})
find_package(gRPC CONFIG REQUIRED)
clearcert_add_test(NAME calibration_health_test SOURCES health_test.cpp support.cpp
                   LIBS ${_calib_libs} gRPC::grpc++)
clearcert_add_test(NAME calibration_sqlite_store_test SOURCES sqlite_store_test.cpp support.cpp
                   LIBS ${_calib_libs})
