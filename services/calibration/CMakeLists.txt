# The calibration service (issue 4): the client library, the store, the gRPC service and the
# `clearcert-calibration` server. docs/calibration-service.md describes them.
find_package(gRPC CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(PostgreSQL REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)  # Debian prometheus-cpp-dev: prometheus-cpp::pull
find_package(Boost 1.74 REQUIRED)  # headers only: Boost.Asio's thread pool (ingest workers)

# What vehicles, evaluators and the CLI link: plain C++ types over the generated stub.
add_library(clearcert_calibration_client src/address_list.cpp src/channel.cpp src/client.cpp
  src/residuals_csv.cpp src/validation.cpp src/wire.cpp)
target_compile_options(clearcert_calibration_client PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_calibration_client
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearcert_calibration_client PUBLIC clearcert::core Threads::Threads
  PRIVATE clearcert_proto)

# The service: store (SQLite or PostgreSQL behind ResidualStore), validation, auth, config,
# gRPC service.
add_library(clearcert_calibration_service
  src/auth.cpp
  src/calibration.cpp
  src/config.cpp
  src/freeze.cpp
  src/health.cpp
  src/metrics.cpp
  src/migrate_store.cpp
  src/monitor.cpp
  src/monitor_state.cpp
  src/open_store.cpp
  src/periodic_task.cpp
  src/postgres/connection.cpp
  src/postgres/copy_in.cpp
  src/postgres/known_sessions.cpp
  src/postgres/listener.cpp
  src/postgres/monitor_tables.cpp
  src/postgres/residual_partitions.cpp
  src/postgres/residual_windows.cpp
  src/postgres_store.cpp
  src/retention.cpp
  src/server.cpp
  src/service.cpp
  src/submit_messages.cpp
  src/session_codec.cpp
  src/session_summary.cpp
  src/postgres/session_summaries.cpp
  src/sqlite/checkpointer.cpp
  src/sqlite/connection.cpp
  src/sqlite/monitor_tables.cpp
  src/sqlite/session_summaries.cpp
  src/sqlite_store.cpp
  src/watch_hub.cpp)
target_compile_options(clearcert_calibration_service PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_calibration_service
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearcert_calibration_service
  PUBLIC clearcert::core Threads::Threads
  PRIVATE clearcert_calibration_client clearcert_config clearcert_proto gRPC::grpc++
          gRPC::grpc++_reflection
          SQLite::SQLite3 PostgreSQL::PostgreSQL yaml-cpp spdlog::spdlog OpenSSL::Crypto
          nlohmann_json::nlohmann_json
          prometheus-cpp::pull Boost::headers)

find_package(CLI11 REQUIRED)
add_executable(clearcert-calibration src/main.cpp)
target_compile_options(clearcert-calibration PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(clearcert-calibration PRIVATE clearcert_calibration_service clearcert_config
                                                    CLI11::CLI11 spdlog::spdlog)
install(TARGETS clearcert-calibration RUNTIME DESTINATION bin)
