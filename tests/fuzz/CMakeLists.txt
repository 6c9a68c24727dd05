# libFuzzer targets (clang only: the `fuzz` preset builds them with every library they use
# instrumented, under ASan + UBSan). docs/error-model.md says what is fuzzed and for how long.
#   track_file_fuzz      bytes → the track-file parser (replay/tracks.hpp)
#   planning_query_fuzz  bytes → a v2::PlanningQuery DDS sample → view_query → certify_query
#                        (the core's margin kernel, which checks the poses) → Certificates
#   planning_query_cdr_fuzz  bytes → a serialized payload → the registered type support's
#                        deserialize (SafeDecoding) → view_query → certify_query
# CTest runs each for CLEARCERT_FUZZ_RUNS executions (default 10^6), starting from the seeds
# and past findings in corpus/<target>/. libFuzzer writes the inputs it finds new into its
# first corpus directory and crash inputs to its artifact prefix: both are in the build tree,
# never in the source. A finding worth keeping is copied into corpus/<target>/ by hand.
# -verbosity=0 leaves out the line per new input, so that a failure's report (the target's
# message, the stack, the input in base64 when it is short) is what the log ends with.
set(CLEARCERT_FUZZ_RUNS 1000000 CACHE STRING "libFuzzer executions per target under ctest")

function(clearcert_add_fuzzer name)
  cmake_parse_arguments(F "" "" "SOURCES;LIBS;INCLUDES;ARGS" ${ARGN})
  set(scratch ${CMAKE_CURRENT_BINARY_DIR}/corpus/${name})
  file(MAKE_DIRECTORY ${scratch})
  add_executable(${name} ${F_SOURCES})
  target_compile_options(${name} PRIVATE ${CLEARCERT_WARNINGS})
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_libraries(${name} PRIVATE ${F_LIBS})
  target_include_directories(${name} PRIVATE ${F_INCLUDES})
  add_test(NAME ${name}
    COMMAND ${name} -runs=${CLEARCERT_FUZZ_RUNS} -timeout=10 -rss_limit_mb=2048 -verbosity=0
            -print_final_stats=1 -artifact_prefix=${CMAKE_CURRENT_BINARY_DIR}/ ${F_ARGS}
            ${scratch} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  set_tests_properties(${name} PROPERTIES TIMEOUT 900)
endfunction()

# The parser and the session split it feeds, not the whole replay library: the fuzz build then
# compiles two of its files instead of thirty (about 100 s of CPU in CI).
find_package(ZLIB REQUIRED)
set(replay_src ${PROJECT_SOURCE_DIR}/replay/src)
clearcert_add_fuzzer(track_file_fuzz
  SOURCES track_file_fuzz.cpp ${replay_src}/tracks.cpp ${replay_src}/sessions.cpp
  LIBS clearcert::core ZLIB::ZLIB
  INCLUDES ${PROJECT_SOURCE_DIR}/replay/include
  ARGS -max_len=4096)

# The evaluator's query path (its messages, per-planner pipelines, calibration state and
# certifier), without gRPC or a DDS participant: the core and the generated v2 types suffice.
set(evaluator_src ${PROJECT_SOURCE_DIR}/services/evaluator/src)
set(query_path ${evaluator_src}/messages.cpp ${evaluator_src}/pipeline.cpp
               ${evaluator_src}/calibration_state.cpp ${evaluator_src}/certifier.cpp)
clearcert_add_fuzzer(planning_query_fuzz
  SOURCES planning_query_fuzz.cpp ${query_path}
  LIBS clearcert::core clearcert_idl
  INCLUDES ${PROJECT_SOURCE_DIR}/services/evaluator/include
  ARGS -max_len=8192)

# The layer below: raw bytes as a received payload, decoded as the evaluator's reader does.
clearcert_add_fuzzer(planning_query_cdr_fuzz
  SOURCES planning_query_cdr_fuzz.cpp ${query_path}
  LIBS clearcert::core clearcert_idl
  INCLUDES ${PROJECT_SOURCE_DIR}/services/evaluator/include
  ARGS -max_len=8192)
