# Support shared by the tests and the benchmarks (never part of a product library): seeded
# synthetic planning queries and outcomes for the evaluator.
add_library(clearcert_synthetic_queries STATIC synthetic_query.cpp)
target_compile_options(clearcert_synthetic_queries PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_synthetic_queries PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearcert_synthetic_queries PUBLIC clearcert_evaluator_wire)

# A Prometheus scrape over a plain loopback socket (the metrics tests of both services).
add_library(clearcert_test_http STATIC http_scrape.cpp)
target_compile_options(clearcert_test_http PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_test_http PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
