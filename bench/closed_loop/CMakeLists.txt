add_executable(bench_closed_loop closed_loop_bench.cpp)
target_compile_options(bench_closed_loop PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(bench_closed_loop PRIVATE clearcert_replay benchmark::benchmark)
target_compile_definitions(bench_closed_loop PRIVATE
  CLEARCERT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
