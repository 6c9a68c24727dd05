add_executable(bench_evaluator evaluator_bench.cpp)
target_compile_options(bench_evaluator PRIVATE ${CLEARCERT_WARNINGS})
target_compile_definitions(bench_evaluator PRIVATE CLEARCERT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(bench_evaluator PRIVATE clearcert_evaluator)
