# The evaluator's tests: pure parts, and real DDS participants + a real calibration server.
add_library(clearcert_evaluator_test_harness STATIC harness.cpp)
target_compile_options(clearcert_evaluator_test_harness PRIVATE ${CLEARCERT_WARNINGS})
target_compile_definitions(clearcert_evaluator_test_harness PRIVATE
  CLEARCERT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_include_directories(clearcert_evaluator_test_harness PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(clearcert_evaluator_test_harness PUBLIC clearcert_evaluator
  clearcert_synthetic_queries
  clearcert_calibration_service clearcert_calibration_client)

# The unit test links the replay to check that both sides compute the same fingerprints.
find_package(SQLite3 REQUIRED)
clearcert_add_test(NAME evaluator_unit_test
  SOURCES units_test.cpp
  LIBS clearcert_evaluator clearcert_evaluator_test_harness clearcert_replay SQLite::SQLite3)
clearcert_add_test(NAME evaluator_dds_test
  SOURCES dds_service_test.cpp
  LIBS clearcert_evaluator clearcert_evaluator_test_harness)
clearcert_add_test(NAME evaluator_watcher_failover_test
  SOURCES watcher_failover_test.cpp
  LIBS clearcert_evaluator clearcert_evaluator_test_harness)

clearcert_add_test(NAME evaluator_process_test
  SOURCES process_test.cpp
  LIBS clearcert_evaluator clearcert_evaluator_test_harness)
target_compile_definitions(evaluator_process_test PRIVATE
  CLEARCERT_EVALUATOR_BIN="$<TARGET_FILE:clearcert-evaluator>")
add_dependencies(evaluator_process_test clearcert-evaluator)

clearcert_add_test(NAME evaluator_demo_test
  SOURCES demo_test.cpp
  LIBS clearcert_evaluator_test_harness WORLD)
target_compile_definitions(evaluator_demo_test PRIVATE
  CLEARCERT_CLI_BIN="$<TARGET_FILE:clearcert>"
  CLEARCERT_BINARY_DIR="${PROJECT_BINARY_DIR}")
add_dependencies(evaluator_demo_test clearcert clearcert-calibration clearcert-evaluator
  clearcert-replay-planner)

clearcert_add_test(NAME evaluator_security_test
  SOURCES security_test.cpp
  LIBS clearcert_evaluator clearcert_evaluator_test_harness)

# /metrics in-process and of the real binary, scraped over loopback HTTP during DDS traffic.
clearcert_add_test(NAME evaluator_metrics_test
  SOURCES metrics_test.cpp
  LIBS clearcert_evaluator clearcert_evaluator_test_harness clearcert_test_http)
target_compile_definitions(evaluator_metrics_test PRIVATE
  CLEARCERT_EVALUATOR_BIN="$<TARGET_FILE:clearcert-evaluator>")
add_dependencies(evaluator_metrics_test clearcert-evaluator)

# The example planner's process against an in-process evaluator on the SUMO test world.
clearcert_add_test(NAME evaluator_replay_planner_test
  SOURCES replay_planner_test.cpp
  LIBS clearcert_evaluator clearcert_evaluator_test_harness WORLD)
target_compile_definitions(evaluator_replay_planner_test PRIVATE
  CLEARCERT_PLANNER_BIN="$<TARGET_FILE:clearcert-replay-planner>")
add_dependencies(evaluator_replay_planner_test clearcert-replay-planner)
