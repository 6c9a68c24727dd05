clearcert_add_test(NAME common_tests
  SOURCES smoke_test.cpp
  LIBS clearcert::core)
