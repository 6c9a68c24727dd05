# Calibration service tests: real servers on 127.0.0.1 (ephemeral ports), real SQLite files.
# None of them reads the recorded traffic: CI's run without recordings leaves them out.
set(CLEARCERT_TEST_LABELS no_recordings)
find_package(SQLite3 REQUIRED)
find_package(spdlog REQUIRED)
find_package(gRPC CONFIG REQUIRED)
# What the test binaries here share (support.hpp, postgres_server.hpp, server_process.hpp,
# health_check.hpp), compiled once rather than once per binary.
add_library(calibration_test_support STATIC support.cpp postgres_server.cpp server_process.cpp
                                            health_check.cpp)
target_compile_options(calibration_test_support PRIVATE ${CLEARCERT_WARNINGS})
target_compile_definitions(calibration_test_support PRIVATE
                           CLEARCERT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(calibration_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(calibration_test_support PUBLIC clearcert_calibration_service
                      clearcert_calibration_client SQLite::SQLite3 spdlog::spdlog gRPC::grpc++)
set(_calib_libs calibration_test_support)

clearcert_add_test(NAME calibration_service_test SOURCES service_test.cpp
                   LIBS ${_calib_libs})
# SubmitResiduals' message allocator: holders reused with their buffers.
clearcert_add_test(NAME calibration_submit_messages_test SOURCES submit_messages_test.cpp
                   LIBS ${_calib_libs} clearcert_proto)
target_include_directories(calibration_submit_messages_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)
# Watch streams, one test on the real binary (its threads are counted).
clearcert_add_test(NAME calibration_watch_test SOURCES watch_test.cpp LIBS ${_calib_libs})
target_compile_definitions(calibration_watch_test PRIVATE
  CLEARCERT_CALIBRATION_BINARY="$<TARGET_FILE:clearcert-calibration>")
add_dependencies(calibration_watch_test clearcert-calibration)
clearcert_add_test(NAME calibration_concurrency_test SOURCES concurrency_test.cpp
                   LIBS ${_calib_libs})
clearcert_add_test(NAME calibration_config_test SOURCES config_test.cpp LIBS ${_calib_libs})
clearcert_add_test(NAME calibration_residuals_csv_test SOURCES residuals_csv_test.cpp
                   LIBS clearcert_calibration_client)
clearcert_add_test(NAME calibration_tls_test SOURCES tls_test.cpp LIBS ${_calib_libs})
clearcert_add_test(NAME calibration_crash_test SOURCES crash_test.cpp
                   LIBS ${_calib_libs})
target_compile_definitions(calibration_crash_test PRIVATE
  CLEARCERT_CALIBRATION_BINARY="$<TARGET_FILE:clearcert-calibration>")
add_dependencies(calibration_crash_test clearcert-calibration)

# Through the real CLI, when it is part of the build.
if(TARGET clearcert)
  find_package(nlohmann_json REQUIRED)
  clearcert_add_test(NAME calibration_replay_test SOURCES replay_roundtrip_test.cpp
                     LIBS ${_calib_libs} nlohmann_json::nlohmann_json WORLD)
  target_compile_definitions(calibration_replay_test PRIVATE
    CLEARCERT_CLI_BINARY="$<TARGET_FILE:clearcert>")
  add_dependencies(calibration_replay_test clearcert)
  clearcert_add_test(NAME calibration_calib_cli_test SOURCES calib_cli_test.cpp
                     LIBS ${_calib_libs})
  target_compile_definitions(calibration_calib_cli_test PRIVATE
    CLEARCERT_CLI_BINARY="$<TARGET_FILE:clearcert>")
  add_dependencies(calibration_calib_cli_test clearcert)
endif()
clearcert_add_test(NAME calibration_listen_test SOURCES listen_test.cpp
                   LIBS ${_calib_libs})
target_compile_definitions(calibration_listen_test PRIVATE
  CLEARCERT_CALIBRATION_BINARY="$<TARGET_FILE:clearcert-calibration>")
add_dependencies(calibration_listen_test clearcert-calibration)
clearcert_add_test(NAME calibration_backup_test SOURCES backup_test.cpp
                   LIBS ${_calib_libs})
clearcert_add_test(NAME calibration_health_test SOURCES health_test.cpp
                   LIBS ${_calib_libs} gRPC::grpc++)
clearcert_add_test(NAME calibration_sqlite_store_test SOURCES sqlite_store_test.cpp
                   LIBS ${_calib_libs})
# The ResidualStore contract, one suite over every back end (store_contract_test.cpp), and the
# PostgreSQL store's own tests, both against a real server (postgres_server.hpp) started once per
# binary: they skip, saying why, only where the PostgreSQL binaries are missing.
find_package(PostgreSQL REQUIRED)
clearcert_add_test(NAME calibration_store_contract_test ONE_PROCESS
                   SOURCES store_contract_test.cpp
                   LIBS ${_calib_libs})
clearcert_add_test(NAME calibration_postgres_store_test ONE_PROCESS
                   SOURCES postgres_store_test.cpp
                   LIBS ${_calib_libs} PostgreSQL::PostgreSQL)
# The store's libpq layer: deferred statements pipelined with the next one, transactions.
clearcert_add_test(NAME calibration_postgres_connection_test ONE_PROCESS
                   SOURCES postgres_connection_test.cpp
                   LIBS ${_calib_libs} PostgreSQL::PostgreSQL)
target_include_directories(calibration_postgres_connection_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)
# The PostgreSQL store's hint of the sessions a replica found stored.
clearcert_add_test(NAME calibration_known_sessions_test SOURCES known_sessions_test.cpp
                   LIBS ${_calib_libs})
target_include_directories(calibration_known_sessions_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)
# Replicas on one PostgreSQL database: watches across servers (LISTEN/NOTIFY), health that
# follows the database, UNAVAILABLE while it is away.
clearcert_add_test(NAME calibration_replicas_test ONE_PROCESS
                   SOURCES replicas_test.cpp
                   LIBS ${_calib_libs} gRPC::grpc++ PostgreSQL::PostgreSQL)

# Clients with several replicas (issue 10): real replicas, the binary and in-process, on one
# PostgreSQL server per binary; the CLI part only where the CLI is built.
clearcert_add_test(NAME calibration_failover_test ONE_PROCESS
                   SOURCES failover_test.cpp dns_responder.cpp
                   LIBS ${_calib_libs} clearcert_test_http)
target_compile_definitions(calibration_failover_test PRIVATE
  CLEARCERT_CALIBRATION_BINARY="$<TARGET_FILE:clearcert-calibration>")
add_dependencies(calibration_failover_test clearcert-calibration)
if(TARGET clearcert)
  target_compile_definitions(calibration_failover_test PRIVATE
    CLEARCERT_CLI_BINARY="$<TARGET_FILE:clearcert>")
  add_dependencies(calibration_failover_test clearcert)
endif()

# The PostgreSQL test harness itself, checked over libpq (a query, not only a port that answers).
clearcert_add_test(NAME calibration_postgres_server_test
                   SOURCES postgres_server_test.cpp
                   LIBS calibration_test_support PostgreSQL::PostgreSQL)

# A client of the standard reflection service the server also serves, generated from the
# definition in Debian's grpc-proto package.
find_package(Protobuf REQUIRED)
find_path(CLEARCERT_GRPC_PROTO_DIR grpc/reflection/v1alpha/reflection.proto
          PATHS /usr/share/grpc-proto REQUIRED)
set(_std_out ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(_std_proto grpc/reflection/v1alpha/reflection)
set(_std_generated ${_std_out}/${_std_proto}.pb.cc ${_std_out}/${_std_proto}.pb.h
                   ${_std_out}/${_std_proto}.grpc.pb.cc ${_std_out}/${_std_proto}.grpc.pb.h)
add_custom_command(
  OUTPUT ${_std_generated}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${_std_out}
  COMMAND protobuf::protoc
    --proto_path=${CLEARCERT_GRPC_PROTO_DIR}
    --cpp_out=${_std_out}
    --grpc_out=${_std_out}
    --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>
    ${CLEARCERT_GRPC_PROTO_DIR}/${_std_proto}.proto
  DEPENDS ${CLEARCERT_GRPC_PROTO_DIR}/${_std_proto}.proto protobuf::protoc gRPC::grpc_cpp_plugin
  COMMENT "protoc + grpc_cpp_plugin: ${_std_proto} (grpc-proto)"
  VERBATIM)
add_library(calibration_test_reflection_proto STATIC ${_std_generated})
target_include_directories(calibration_test_reflection_proto SYSTEM PUBLIC ${_std_out})
target_link_libraries(calibration_test_reflection_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
clearcert_add_test(NAME calibration_reflection_test SOURCES reflection_test.cpp
                   LIBS calibration_test_reflection_proto)
target_compile_definitions(calibration_reflection_test PRIVATE
  CLEARCERT_CALIBRATION_BINARY="$<TARGET_FILE:clearcert-calibration>")
add_dependencies(calibration_reflection_test clearcert-calibration)

# SQLite -> PostgreSQL migration (`--migrate-from`), against one real server per binary.
clearcert_add_test(NAME calibration_migrate_test ONE_PROCESS
                   SOURCES migrate_test.cpp
                   LIBS ${_calib_libs} PostgreSQL::PostgreSQL)
target_compile_definitions(calibration_migrate_test PRIVATE
  CLEARCERT_CALIBRATION_BINARY="$<TARGET_FILE:clearcert-calibration>")
add_dependencies(calibration_migrate_test clearcert-calibration)
# Per-session summaries (FreezeVersion in sessions, not windows) against a recomputation from the
# windows, on SQLite and on one real PostgreSQL server for the binary.
clearcert_add_test(NAME calibration_session_summary_test ONE_PROCESS
                   SOURCES session_summary_test.cpp
                   LIBS ${_calib_libs} PostgreSQL::PostgreSQL)
target_include_directories(calibration_session_summary_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)
# Retention of raw windows: days from an injected clock, retirement, what survives it, on SQLite
# and on one real PostgreSQL server for the binary.
clearcert_add_test(NAME calibration_retention_test ONE_PROCESS
                   SOURCES retention_test.cpp
                   LIBS ${_calib_libs} PostgreSQL::PostgreSQL)
target_include_directories(calibration_retention_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)

# The coverage monitor and drift alarm: store records on SQLite and one real PostgreSQL server
# for the binary, passes with an injected clock, a real server's RPCs, metrics and CLI.
clearcert_add_test(NAME calibration_monitor_test ONE_PROCESS
                   SOURCES monitor_test.cpp
                   LIBS ${_calib_libs} clearcert_test_http PostgreSQL::PostgreSQL)
target_include_directories(calibration_monitor_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)
if(TARGET clearcert)
  target_compile_definitions(calibration_monitor_test PRIVATE
    CLEARCERT_CLI_BINARY="$<TARGET_FILE:clearcert>")
  add_dependencies(calibration_monitor_test clearcert)
endif()

# The fleet script as an operator runs it (deploy/fleet/up.sh --check): a PostgreSQL cluster,
# two replica processes on ephemeral ports, a round trip and a watch across them; twice on one
# --dir, whose second check must use the versions it froze, not versions 1 and 2.
if(TARGET clearcert)
  add_test(NAME fleet_up_check
    COMMAND sh -c "d=$(mktemp -d /tmp/clearcert-fleet-check.XXXXXX) && \"$0\" --dir \"$d\" --pg-port 0 --ports 0,0 --check && \"$0\" --dir \"$d\" --pg-port 0 --ports 0,0 --check; rc=$?; rm -rf \"$d\"; exit $rc"
            ${PROJECT_SOURCE_DIR}/deploy/fleet/up.sh)
  set_tests_properties(fleet_up_check PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77
    LABELS no_recordings ENVIRONMENT "CLEARCERT_BUILD_DIR=${CMAKE_BINARY_DIR}")
endif()

# /metrics of an in-process server and of the real binary, scraped over loopback HTTP.
clearcert_add_test(NAME calibration_metrics_test
                   SOURCES metrics_test.cpp
                   LIBS ${_calib_libs} clearcert_test_http)
target_compile_definitions(calibration_metrics_test PRIVATE
  CLEARCERT_CALIBRATION_BINARY="$<TARGET_FILE:clearcert-calibration>")
target_include_directories(calibration_metrics_test PRIVATE
                           ${PROJECT_SOURCE_DIR}/services/calibration/src)
add_dependencies(calibration_metrics_test clearcert-calibration)
