find_package(GTest REQUIRED)
include(GoogleTest)

# clearcert_add_test(NAME name SOURCES ... LIBS ...): one GoogleTest binary, its tests
# discovered by CTest.
function(clearcert_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  target_compile_options(${T_NAME} PRIVATE ${CLEARCERT_WARNINGS})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest_main GTest::gmock)
  target_include_directories(${T_NAME} PRIVATE ${CMAKE_CURRENT_FUNCTION_LIST_DIR})  # shared test helpers
  target_compile_definitions(${T_NAME} PRIVATE
    CLEARCERT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    CLEARCERT_DATA_DIR="${PROJECT_SOURCE_DIR}/../shared/data")
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

add_subdirectory(common)
if(CLEARCERT_BUILD_SERVICES)
  add_subdirectory(replay)
  add_subdirectory(calibration)
  add_subdirectory(evaluator)
  add_subdirectory(interop)
endif()
