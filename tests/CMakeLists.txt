find_package(GTest REQUIRED)
include(GoogleTest)

# The SUMO world the tests replay where they need traffic: made at test time (a few seconds)
# by `clearcert simulate`, reused while its inputs are unchanged. Recorded INTERACTION data is
# optional: $CLEARCERT_DATA_DIR (default ../shared/data) at run time; its tests skip without it.
set(CLEARCERT_TEST_WORLD ${CMAKE_BINARY_DIR}/tests/sumo-world)

# clearcert_add_test(NAME name SOURCES ... LIBS ... [WORLD] [ONE_PROCESS]): one GoogleTest
# binary, its tests discovered by CTest; WORLD: they need the SUMO world; ONE_PROCESS: the
# binary is one CTest test, so that its tests share what is costly to start (a PostgreSQL
# server) instead of starting it once per test.
function(clearcert_add_test)
  cmake_parse_arguments(T "WORLD;ONE_PROCESS" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_compile_options(${T_NAME} PRIVATE ${CLEARCERT_WARNINGS})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest_main GTest::gmock)
  target_include_directories(${T_NAME} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR})  # shared test helpers
  target_compile_definitions(${T_NAME} PRIVATE
    CLEARCERT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CLEARCERT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data"
    CLEARCERT_SUMO_WORLD="${CLEARCERT_TEST_WORLD}")
  set(fixture "")
  if(T_WORLD)
    set(fixture FIXTURES_REQUIRED sumo_world)
  endif()
  # A directory that sets CLEARCERT_TEST_LABELS labels every test it adds (e.g. no_recordings).
  if(CLEARCERT_TEST_LABELS)
    list(APPEND fixture LABELS "${CLEARCERT_TEST_LABELS}")
  endif()
  if(T_ONE_PROCESS)
    add_test(NAME ${T_NAME} COMMAND ${T_NAME})
    set_tests_properties(${T_NAME} PROPERTIES TIMEOUT 600 ${fixture})
  else()
    gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600 ${fixture})
  endif()
endfunction()

# clearcert_add_cli_test(NAME name STATUS status OUTPUT regex ARGS ...): one run of the
# clearcert binary with ARGS that must exit with STATUS and print something matching OUTPUT
# (stdout and stderr together). PASS_REGULAR_EXPRESSION alone would ignore the exit status.
function(clearcert_add_cli_test)
  cmake_parse_arguments(T "" "NAME;STATUS;OUTPUT" "ARGS" ${ARGN})
  add_test(NAME ${T_NAME}
    COMMAND ${CMAKE_COMMAND} -DEXPECT_STATUS=${T_STATUS} "-DEXPECT_OUTPUT=${T_OUTPUT}"
            -P ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/support/expect_output.cmake
            -- $<TARGET_FILE:clearcert> ${T_ARGS})
endfunction()

if(CLEARCERT_BUILD_SERVICES)
  add_test(NAME sumo_world
    COMMAND clearcert simulate --out ${CLEARCERT_TEST_WORLD} --minutes 8 --recording-minutes 4
            --seed 7 --quiet)
  set_tests_properties(sumo_world PROPERTIES FIXTURES_SETUP sumo_world TIMEOUT 300)
  # fastddsgen preprocesses each IDL in this build tree's own temp dir (idl/CMakeLists.txt), not
  # in /tmp, where concurrent builds on one machine overwrote each other's files.
  add_test(NAME idl_fastddsgen_private_temp_dir
    COMMAND ${CMAKE_COMMAND} -E cat ${CMAKE_BINARY_DIR}/idl/fastddsgen-tmp/types.idl.cc)
  set_tests_properties(idl_fastddsgen_private_temp_dir PROPERTIES
    PASS_REGULAR_EXPRESSION "${PROJECT_SOURCE_DIR}/idl/clearcert/v2/types.idl")
endif()

add_subdirectory(common)
if(CLEARCERT_BUILD_SERVICES)
  add_subdirectory(replay)
  add_subdirectory(sumo)
  add_subdirectory(config)
  add_subdirectory(calibration)
  add_subdirectory(evaluator)
  add_subdirectory(interop)
endif()
