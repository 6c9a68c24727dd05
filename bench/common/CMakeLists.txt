find_package(box2d REQUIRED)
add_executable(bench_margins margins_bench.cpp)
target_compile_options(bench_margins PRIVATE ${CLEARCERT_WARNINGS})
target_link_libraries(bench_margins PRIVATE clearcert::core box2d::box2d benchmark::benchmark)
