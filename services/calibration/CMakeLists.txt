# The calibration service (issue 4): the client library, the store, the gRPC service and the
# `clearcert-calibration` server. docs/calibration-service.md describes them.
find_package(gRPC CONFIG REQUIRED)
find_package(SQLite3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(OpenSSL REQUIRED COMPONENTS Crypto)
find_package(Threads REQUIRED)

# What vehicles, evaluators and the CLI link: plain C++ types over the generated stub.
add_library(clearcert_calibration_client src/client.cpp src/wire.cpp)
target_compile_options(clearcert_calibration_client PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_calibration_client
  PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
  PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(clearcert_calibration_client PUBLIC Threads::Threads PRIVATE clearcert_proto)
