# Core library tests: one file per header. Box2D and Boost.Geometry are test-only oracles for
# the exact distance d*.
find_package(box2d REQUIRED)
find_package(Boost REQUIRED)

clearcert_add_test(NAME common_tests
  SOURCES
    conformal_test.cpp
    evaluation_test.cpp
    features_test.cpp
    fingerprint_test.cpp
    geometry_test.cpp
    risk_test.cpp
    selection_test.cpp
    trajectory_test.cpp
  LIBS clearcert::core box2d::box2d Boost::headers)
