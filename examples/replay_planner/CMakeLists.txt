# clearcert-replay-planner: an example planner, a client of the evaluator over DDS. It builds
# its queries with the replay library and speaks the evaluator's wire types; the evaluator
# itself links neither this nor the replay.
find_package(CLI11 REQUIRED)

add_executable(clearcert-replay-planner main.cpp replay_planner.cpp)
target_compile_options(clearcert-replay-planner PRIVATE ${CLEARCERT_WARNINGS})
target_include_directories(clearcert-replay-planner PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(clearcert-replay-planner
  PRIVATE clearcert_evaluator_wire clearcert_replay clearcert_config CLI11::CLI11)
install(TARGETS clearcert-replay-planner RUNTIME DESTINATION bin)
