find_package(ZLIB REQUIRED)
find_package(nlohmann_json REQUIRED)
clearcert_add_test(NAME replay_tests
  SOURCES clearance_stats_test.cpp closed_loop_svg_test.cpp closed_loop_test.cpp lane_map_test.cpp loader_test.cpp map_pipeline_test.cpp scenario_test.cpp
          sessions_test.cpp study_test.cpp test_data.cpp test_map.cpp vehicle_model_test.cpp
  LIBS clearcert_replay ZLIB::ZLIB nlohmann_json::nlohmann_json WORLD)

# The real `clearcert replay` binary on one site of the SUMO test world (2 recordings): it
# prints Table I, writes the same results.json at 1 and 2 threads, and names a bad data
# directory.
if(TARGET clearcert)
  # `--sessions` through the binary, on track files the test writes itself.
  clearcert_add_test(NAME replay_cli_test
    SOURCES cli_test.cpp sessions_cli_test.cpp test_data.cpp test_map.cpp
    LIBS clearcert_replay ZLIB::ZLIB)
  target_compile_definitions(replay_cli_test PRIVATE
    CLEARCERT_CLI_BINARY="$<TARGET_FILE:clearcert>")
  add_dependencies(replay_cli_test clearcert)

  set(replay_site ${CLEARCERT_TEST_WORLD}/SUMO_Intersection_Signalised)
  set(replay_out ${CMAKE_CURRENT_BINARY_DIR}/cli-out)
  clearcert_add_cli_test(NAME replay_cli_threads1 STATUS 0
    OUTPUT "\\| cvar0\\.10 \\| 0\\.05 \\| "
    ARGS replay --data ${replay_site} --out ${replay_out}/t1 --threads 1 --quiet)
  set_tests_properties(replay_cli_threads1 PROPERTIES FIXTURES_SETUP replay_cli
    FIXTURES_REQUIRED sumo_world)
  clearcert_add_cli_test(NAME replay_cli_threads2 STATUS 0
    OUTPUT "\\| nominal \\| 0\\.10 \\| "
    ARGS replay --data ${replay_site} --out ${replay_out}/t2 --threads 2 --quiet)
  set_tests_properties(replay_cli_threads2 PROPERTIES FIXTURES_SETUP replay_cli
    FIXTURES_REQUIRED sumo_world)
  add_test(NAME replay_cli_same_results
    COMMAND ${CMAKE_COMMAND} -E compare_files ${replay_out}/t1/results.json
            ${replay_out}/t2/results.json)
  set_tests_properties(replay_cli_same_results PROPERTIES FIXTURES_REQUIRED replay_cli)
  clearcert_add_cli_test(NAME replay_cli_huge_samples STATUS 2
    OUTPUT "invalid argument: --samples: must be at most 4096"
    ARGS replay --data ${replay_site} --out ${replay_out}/huge --samples 100000000
         --quiet)
  set_tests_properties(replay_cli_huge_samples PROPERTIES FIXTURES_REQUIRED sumo_world)
  clearcert_add_cli_test(NAME replay_cli_bad_data STATUS 2
    OUTPUT "invalid argument: --data: [^ ]*no-such-dir does not exist"
    ARGS replay --data ${replay_out}/no-such-dir --out ${replay_out}/bad --quiet)
  # `clearcert closed-loop` on the same site: byte-identical outputs at 1 and 2 threads, the
  # paper's table on stdout, and a bad setting named.
  set(closed_loop_out ${CMAKE_CURRENT_BINARY_DIR}/closed-loop-out)
  clearcert_add_cli_test(NAME closed_loop_cli_threads1 STATUS 0
    OUTPUT "\\| Minimum clearance \\[m\\] \\| "
    ARGS closed-loop --data ${replay_site} --out ${closed_loop_out}/t1 --threads 1
         --rollout-seconds 6 --quiet)
  set_tests_properties(closed_loop_cli_threads1 PROPERTIES FIXTURES_SETUP closed_loop_cli
    FIXTURES_REQUIRED sumo_world)
  clearcert_add_cli_test(NAME closed_loop_cli_threads2 STATUS 0
    OUTPUT "Closed-loop certificate"
    ARGS closed-loop --data ${replay_site} --out ${closed_loop_out}/t2 --threads 2
         --rollout-seconds 6 --quiet)
  set_tests_properties(closed_loop_cli_threads2 PROPERTIES FIXTURES_SETUP closed_loop_cli
    FIXTURES_REQUIRED sumo_world)
  foreach(output results.json windows.csv report.md)
    add_test(NAME closed_loop_cli_same_${output}
      COMMAND ${CMAKE_COMMAND} -E compare_files ${closed_loop_out}/t1/${output}
              ${closed_loop_out}/t2/${output})
    set_tests_properties(closed_loop_cli_same_${output} PROPERTIES FIXTURES_REQUIRED closed_loop_cli)
  endforeach()
  clearcert_add_cli_test(NAME closed_loop_cli_bad_replan STATUS 2
    OUTPUT "invalid argument: --replan-seconds: must be positive"
    ARGS closed-loop --data ${replay_site} --out ${closed_loop_out}/bad
         --replan-seconds 0 --quiet)
  set_tests_properties(closed_loop_cli_bad_replan PROPERTIES FIXTURES_REQUIRED sumo_world)
endif()
