find_package(ZLIB REQUIRED)
clearcert_add_test(NAME replay_tests
  SOURCES loader_test.cpp scenario_test.cpp study_test.cpp test_data.cpp
  LIBS clearcert_replay ZLIB::ZLIB)
