# Support shared by the tests and the benchmarks (never part of a product library): seeded
# synthetic planning queries and outcomes for the evaluator.
add_library(clearcert_synthetic_queries STATIC synthetic_query.cpp)
target_compile_options(clearcert_synthetic_queries PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert_synthetic_queries PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearcert_synthetic_queries PUBLIC clearcert_evaluator_wire)
