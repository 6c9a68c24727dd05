# The evaluator service: the wire library clearcert_evaluator_wire (DDS participant, message
# validation and conversion — what planners link too), the service library clearcert_evaluator
# and the clearcert-evaluator daemon. It depends on the core and the calibration client only;
# the example planner is examples/replay_planner. docs/evaluator.md describes them.
find_package(SQLite3 REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(spdlog REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Threads REQUIRED)
find_package(prometheus-cpp CONFIG REQUIRED)  # Debian prometheus-cpp-dev: prometheus-cpp::pull
find_package(tinyxml2 REQUIRED)  # the QoS file's own profile names (Fast DDS parses with it too)

add_library(clearcert_evaluator_wire
  src/dds.cpp
  src/messages.cpp
)
target_compile_options(clearcert_evaluator_wire PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_evaluator_wire PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(clearcert_evaluator_wire PUBLIC clearcert::core clearcert_idl
                                                PRIVATE tinyxml2::tinyxml2)

add_library(clearcert_evaluator
  src/calibration_state.cpp
  src/certifier.cpp
  src/config.cpp
  src/metrics.cpp
  src/pending_windows.cpp
  src/pipeline.cpp
  src/service.cpp
  src/shipper.cpp
  src/spool.cpp
  src/watcher.cpp
)
target_compile_options(clearcert_evaluator PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_evaluator PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(clearcert_evaluator
  PUBLIC clearcert::core clearcert_evaluator_wire clearcert_calibration_client
  PRIVATE clearcert_config SQLite::SQLite3 yaml-cpp spdlog::spdlog Threads::Threads
          prometheus-cpp::pull)

add_executable(clearcert-evaluator src/evaluator_main.cpp)
target_compile_options(clearcert-evaluator PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(clearcert-evaluator PRIVATE clearcert_evaluator clearcert_config CLI11::CLI11
                                                  spdlog::spdlog)
install(TARGETS clearcert-evaluator RUNTIME DESTINATION bin)
