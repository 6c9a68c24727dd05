# Core library tests: one file per header. Box2D and Boost.Geometry are test-only oracles for
# the exact distance d*.
find_package(box2d REQUIRED)
find_package(Boost REQUIRED)

clearcert_add_test(NAME common_tests
  SOURCES
    conformal_test.cpp
    evaluation_test.cpp
    exchangeability_test.cpp
    features_test.cpp
    fingerprint_test.cpp
    geometry_test.cpp
    held_out_test.cpp
    percentile_test.cpp
    risk_test.cpp
    rng_test.cpp
    selection_test.cpp
    session_rate_test.cpp
    trajectory_test.cpp
  LIBS clearcert::core box2d::box2d Boost::headers)

# The batched kernel's narrower instruction-set variants, on whatever machine runs the tests.
foreach(isa avx2 baseline)
  add_test(NAME CertifiedMargins.Variant_${isa}
    COMMAND common_tests --gtest_filter=CertifiedMargins.*:TrajectoryMargins.*)
  set_tests_properties(CertifiedMargins.Variant_${isa} PROPERTIES
    ENVIRONMENT CLEARCERT_KERNEL_ISA=${isa} TIMEOUT 300)
endforeach()

# Install/export: the core's own install rules (its build folder), into a fresh prefix, then a
# consumer project built against that prefix only.
set(consumer_flags "")
if(CLEARCERT_SANITIZE)
  set(consumer_flags "-fsanitize=address,undefined")
endif()
add_test(NAME CoreInstall.FindPackageFromOutsideProject
  COMMAND ${CMAKE_COMMAND}
    -DCORE_BUILD_DIR=${PROJECT_BINARY_DIR}/common
    -DCONSUMER_SOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/consumer
    -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_test
    -DGENERATOR=${CMAKE_GENERATOR}
    -DCXX_COMPILER=${CMAKE_CXX_COMPILER}
    -DCXX_FLAGS=${consumer_flags}
    -P ${CMAKE_CURRENT_SOURCE_DIR}/install_test.cmake)
set_tests_properties(CoreInstall.FindPackageFromOutsideProject PROPERTIES TIMEOUT 300)
