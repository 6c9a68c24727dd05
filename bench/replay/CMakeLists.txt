add_executable(bench_replay replay_bench.cpp)
target_compile_options(bench_replay PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(bench_replay PRIVATE clearcert_replay benchmark::benchmark)
target_compile_definitions(bench_replay PRIVATE
  CLEARCERT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
